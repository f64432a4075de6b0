"""build_table's gather of the GPU state (gpu/state.py `DeviceParticles.reorder`), run on the
CPU: CuPy is stood in for by NumPy arrays whose device addresses are their host addresses
(tests/host_cuda.py), and the reorder_data kernel (gpu/table.cu) by the same loop in NumPy.
What it checks is the bookkeeping a device run would otherwise be the first to see: the
sorted keys alone give each row's origin (sorted_index[key mod N]), the 'scratch' gather's
groups, offsets and copies back, the 'double' gather's buffer swaps, and the arrays that are
not gathered."""

from __future__ import annotations

import ctypes
import sys

import host_cuda
import numpy as np
import pytest

from twinsph import cases
from twinsph.geometry import build_particles
from twinsph.gpu.layout import GATHERED, RECOMPUTED, particle_fields


@pytest.fixture
def host_cupy(monkeypatch):
    """The host stand-in for `cupy` (tests/host_cuda.py), of which only the arrays are used
    here: reorder_data below is NumPy, so no kernel is compiled."""
    fake = host_cuda.make_module()
    monkeypatch.setitem(sys.modules, "cupy", fake)
    return fake


def _rows(address: int, n: int, row_bytes: int) -> np.ndarray:
    """The (n, row_bytes) bytes at a host address."""
    buffer = (ctypes.c_uint8 * (n * row_bytes)).from_address(int(address))
    return np.frombuffer(buffer, np.uint8).reshape(n, row_bytes)


def reorder_data(grid, block, args) -> None:
    """gpu/table.cu reorder_data, in NumPy: row i of each target takes the row of the
    particle the i-th sorted key names, where sorted_index says it is stored."""
    sorted_key, sorted_index, sources, targets, row_words, word_bytes, n = args
    n = int(n)
    origin = np.asarray(sorted_index)[np.asarray(sorted_key) % n]
    for array in range(grid[1]):
        row_bytes = int(row_words[array]) * int(word_bytes[array])
        source = _rows(sources[array], n, row_bytes).copy()
        _rows(targets[array], n, row_bytes)[...] = source[origin]


def _particles():
    scene = cases.get("dam-break-body", 2, dx=0.0146)
    particles, _ = build_particles(scene, scene.resolve())
    return particles


def _snapshot(state) -> dict[str, np.ndarray]:
    return {f.name: state.array(f.name).get() for f in state.fields if f.storage != "frame"}


@pytest.mark.parametrize("gather", ["double", "scratch"])
def test_each_sort_moves_every_gathered_row_with_its_particle(host_cupy, gather):
    from twinsph.gpu.state import DeviceParticles

    particles = _particles()
    fields = particle_fields(2, np.float32, has_frames=True, has_bodies=True,
                             integrator="predictor-corrector", shifting=True)
    state = DeviceParticles(particles, fields, n_cells=64, real=np.float32, gather=gather)
    n = state.n
    rng = np.random.default_rng(7)
    for name in ("drho", "acc", "visc_max"):  # recomputed: must not move
        state.array(name)[...] = rng.random(state.array(name).shape)
    for round_ in range(3):  # odd and even: the double buffers end either way round
        before = _snapshot(state)
        original_id = before["original_id"]
        buckets = rng.integers(0, 50, n)
        state.sort_key[...] = buckets * n + original_id  # as calc_hash writes them
        order = np.argsort(state.sort_key.get(), kind="stable")  # what argsort gave
        state.sort_key.sort()
        state.reorder(reorder_data)
        after = _snapshot(state)
        for f in fields:
            if f.storage == GATHERED:
                assert np.array_equal(after[f.name], before[f.name][order]), (round_, f.name)
            elif f.storage == RECOMPUTED and not (gather == "scratch" and f.name == "acc"):
                assert np.array_equal(after[f.name], before[f.name]), (round_, f.name)
        # find_cell_range: where each particle is stored now, for the next sort
        state.sorted_index[after["original_id"]] = np.arange(n, dtype=np.int32)
    if gather == "scratch":
        # acc's buffer is the scratch: no memory of its own (its rows are dead in the gather)
        assert np.shares_memory(state.acc, state.scratch)
        assert not state.back and state.parity == 0
        assert len(state.groups) < len(state.gathered)
    else:
        assert state.parity == 1  # three swaps


def test_the_two_gathers_store_the_same_state(host_cupy):
    from twinsph.gpu.state import DeviceParticles

    particles = _particles()
    fields = particle_fields(2, np.float64, has_frames=True, has_bodies=True,
                             integrator="verlet", shifting=False)
    states = {g: DeviceParticles(particles, fields, 64, np.float64, g)
              for g in ("double", "scratch")}
    n = particles.n
    keys = np.random.default_rng(3).permutation(n) * n + np.arange(n)
    for state in states.values():
        state.sort_key[...] = keys
        state.sort_key.sort()
        state.reorder(reorder_data)
    double, scratch = (_snapshot(states[g]) for g in ("double", "scratch"))
    for name in double:
        if name != "acc":  # the scratch's buffer under 'scratch': the force rewrites it
            assert np.array_equal(double[name], scratch[name]), name
    # the scene order comes back through original_id
    for name in ("x", "rho", "kind"):
        stored = states["scratch"].to_scene_order(name)
        assert np.array_equal(stored, np.asarray(getattr(particles, name), stored.dtype)), name
