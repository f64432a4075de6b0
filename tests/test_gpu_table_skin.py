"""The GPU's table skin mirrors the reference's (tests/test_table_skin.py): the same builds
on the same steps, every pair inside the support listed through a kept table, whole runs
equal to the reference's, float32 runs equal to runs that sort every step to round-off,
and restarts bit-identical. Marked `gpu` (a CUDA device, or the host emulation)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cupy")

from twinsph import Simulation, cases  # noqa: E402
from twinsph.backends import gpu_available  # noqa: E402
from twinsph.checkpoint import write_checkpoint  # noqa: E402

_OK, _DETAIL = gpu_available()
pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not _OK, reason=f"needs a CUDA device: {_DETAIL}"),
]

#: Positions after a whole run, relative to the domain size (tests/test_gpu.py RUN_RTOL).
RUN_RTOL = 1e-8


def _pairs(backend) -> set:
    return {tuple(p) for p in backend.neighbour_pairs().tolist()}


@pytest.mark.parametrize("dim, cells_per_support", [(2, 1), (2, 3), (3, 2)])
def test_a_table_lists_every_pair_after_moves_of_up_to_half_the_skin(dim, cells_per_support):
    """Every particle moved by up to s/2 in its own direction after the build: the GPU's
    table (which walks the stencil of each particle's cell as it is now) still lists
    exactly the pairs inside the support."""
    import cupy

    from twinsph.gpu.backend import GpuBackend
    from twinsph.particles import LOST
    from twinsph.reference.table import brute_force_pairs

    scene = cases.get("dam-break", dim, dx=0.0146 if dim == 2 else 0.0292, table_skin=0.3,
                      cells_per_support=cells_per_support)
    sim = Simulation(scene, backend="reference")
    particles, bodies = sim.backend.state()
    gpu = GpuBackend(particles, bodies, sim.params, sim.plan, sim.domain, "float64")
    gpu.build_table()
    rng = np.random.default_rng(7)
    step = rng.normal(size=(particles.n, dim))
    step *= (0.5 * sim.params.skin * rng.uniform(0.0, 1.0, (particles.n, 1))
             / np.linalg.norm(step, axis=1, keepdims=True))
    gpu.particles.x[...] += cupy.asarray(step)  # rows in sorted order: any direction will do
    assert gpu.table_is_kept()
    now = gpu.state()[0]
    grid = gpu.grid
    exact = brute_force_pairs(now.x, now.kind != LOST, grid.periodic, grid.box_length,
                              grid.support)
    assert _pairs(gpu) == {tuple(p) for p in exact.tolist()}


@pytest.mark.parametrize("name, dim, params", [
    ("dam-break", 2, {"dx": 0.0146, "integrator": "verlet-dualsphysics"}),
    ("dam-break", 3, {"dx": 0.0292, "cells_per_support": 2}),
    ("taylor-green", 2, {"dx": 0.05, "integrator": "predictor-corrector"}),  # periodic
])
def test_kept_tables_list_the_reference_pairs_and_runs_match_it_float64(name, dim, params):
    """Step by step: the table is kept on the same steps on both backends, lists the same
    pairs (every pair inside the support), and the positions stay within RUN_RTOL."""
    scene = cases.get(name, dim, table_skin=0.2, **params)
    ref = Simulation(scene, backend="reference")
    gpu = Simulation(scene, backend="gpu", precision="float64")
    lo, hi = ref.domain
    size = float(np.max(np.asarray(hi) - np.asarray(lo)))
    for step in range(60):
        for sim in (ref, gpu):
            sim.step()
        assert gpu.backend.table_builds == ref.backend.table_builds, step
        if step % 10 == 9:
            assert _pairs(gpu.backend) == _pairs(ref.backend), step
    assert ref.backend.table_builds < 30
    error = np.abs(gpu.backend.state()[0].x - ref.backend.state()[0].x).max() / size
    assert error <= RUN_RTOL


def test_float32_run_with_a_skin_matches_one_that_sorts_every_step():
    """In float32 the sums' order shows: the two runs agree to float32 round-off grown over
    the steps, far below a particle spacing."""
    ends = []
    for skin in (0.0, 0.25):
        sim = Simulation(cases.get("dam-break", 2, dx=0.0146, table_skin=skin,
                                   integrator="verlet-dualsphysics"),
                         backend="gpu", precision="float32")
        sim.run(1e9, max_steps=100, progress=False)
        ends.append(sim.backend.state()[0].x)
        if skin:
            assert sim.backend.table_builds < 40
    assert np.abs(ends[1] - ends[0]).max() < 0.01 * 0.0146


def test_a_particle_leaving_the_grid_is_dropped_as_on_the_reference():
    """A fluid particle flung out of the domain forces a rebuild on both backends, which
    drop it on the same step (tests/test_gpu.py's drop test, with a skin)."""
    scene = cases.get("hydrostatic", 2, dx=0.025, on_leave="drop", table_skin=0.3)
    top = scene.fluid_boxes[0].hi[1]
    scene.add_fluid_particles([[0.5, top + 0.1]], [[0.0, 60.0]])
    ref = Simulation(scene, backend="reference")
    gpu = Simulation(scene, backend="gpu", precision="float64")
    for step in range(150):
        for sim in (ref, gpu):
            sim.step()
        assert gpu.backend.table_builds == ref.backend.table_builds, step
    assert ref.backend.lost == gpu.backend.lost == 1
    assert np.array_equal(gpu.backend.state()[0].kind, ref.backend.state()[0].kind)


def test_a_particle_leaving_the_grid_under_a_table_kept_on_trust_is_dropped_not_a_fault():
    """One-pass: the table is kept on trust, and a particle flung out of the grid meanwhile
    fails the check. The rebuild drops it (on_leave='drop'), as on the reference, and no
    watch reports it as having left the domain first."""
    scene = cases.get("dam-break", 2, dx=0.0146, on_leave="drop", table_skin=0.3,
                      integrator="verlet-dualsphysics")
    top = scene.fluid_boxes[0].hi[1]
    scene.add_fluid_particles([[0.05, top + 0.1]], [[0.0, 60.0]])
    ref = Simulation(scene, backend="reference")
    gpu = Simulation(scene, backend="gpu", precision="float64")
    for sim in (ref, gpu):
        sim.run(1e9, max_steps=150, progress=False)  # raises on a fault
    assert ref.backend.lost == gpu.backend.lost == 1
    assert gpu.backend.table_builds == ref.backend.table_builds
    assert np.array_equal(gpu.backend.state()[0].kind, ref.backend.state()[0].kind)


def test_gpu_restart_with_a_skin_is_bit_identical(tmp_path):
    scene = cases.get("dam-break", 2, dx=0.015, table_skin=0.3,
                      integrator="verlet-dualsphysics")
    whole = Simulation(scene, backend="gpu", precision="float64")
    whole.run(1e9, progress=False, max_steps=80)
    first = Simulation(scene, backend="gpu", precision="float64")
    first.run(1e9, progress=False, max_steps=43)
    builds = first.backend.table_builds
    first.step()
    assert first.backend.table_builds == builds  # the checkpoint falls on a kept table
    path = write_checkpoint(tmp_path / "checkpoint.npz", first)
    second = Simulation.from_checkpoint(path)
    second.run(1e9, progress=False, max_steps=36)
    a, b = whole.backend.state()[0], second.backend.state()[0]
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
    assert np.array_equal(a.rho, b.rho)


def test_a_table_kept_on_trust_that_fails_its_check_is_built_and_the_pass_run_again():
    """One-pass: the table is kept on the trend of the moves, the pass queued, and the
    measure read after. A particle that jumps past half the skin fails that check: the
    table is built and the pass run again, giving the rates of a table built outright."""
    from twinsph.gpu.backend import GpuBackend
    from twinsph.particles import FLUID

    scene = cases.get("dam-break", 2, dx=0.0146, table_skin=0.3,
                      integrator="verlet-dualsphysics")
    sim = Simulation(scene, backend="gpu", precision="float64")
    for _ in range(3):
        sim.step()
    gpu = sim.backend
    assert gpu.table_redos == 0
    fluid_rows = np.flatnonzero(gpu.particles.kind.get() == FLUID)
    row = int(fluid_rows[len(fluid_rows) // 2])
    gpu.particles.x[row, 0] += 0.6 * sim.params.skin  # past half the skin in one go
    gpu.build_table()  # kept on trust: the trend says the table lasts
    assert gpu.table_redos == 0 and gpu._on_trust
    gpu.compute_rates()
    rates = gpu.derivatives()  # the check: built, and the pass run again
    assert gpu.table_redos == 1 and not gpu._on_trust
    particles, bodies = gpu.state()
    fresh = GpuBackend(particles, bodies, sim.params, sim.plan, sim.domain, "float64")
    fresh.build_table()
    fresh.compute_rates()
    expected = fresh.derivatives()
    for name in ("acc", "drho", "visc_max"):
        assert np.array_equal(rates[name], expected[name]), name
