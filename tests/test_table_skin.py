"""The table skin: cells of (2h + s)/n, and a table kept from step to step while no particle
has moved more than s/2 since it was built (twinsph/grid.py). Kept tables list every pair
inside the support at every step, runs match the ones that rebuild every step to round-off,
and restarts and the multi-core path stay bit-identical."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twinsph
from twinsph import cases
from twinsph.checkpoint import write_checkpoint
from twinsph.grid import MAX_CELLS_PER_SUPPORT, MAX_TABLE_SKIN, keeps_table
from twinsph.particles import FLUID, LOST
from twinsph.reference.table import (
    brute_force_pairs,
    build_table,
    largest_displacement,
    make_grid,
    n_cells,
    table_pairs,
)


def _sorted(pairs: np.ndarray) -> np.ndarray:
    pairs = np.asarray(pairs).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, MAX_CELLS_PER_SUPPORT), skin=st.floats(0.0, MAX_TABLE_SKIN),
       cells=st.integers(0, 12), periodic=st.booleans())
def test_cells_widen_by_the_skin_and_the_reach_stays_n(n, skin, cells, periodic):
    """Cells of (2h + s)/n on a free axis, of at least that on a periodic one, and the reach
    of the grid is n either way."""
    h = 0.01
    edge = (2 * h + skin * h) / n
    length = edge * (2 * n + 1 + cells) * (1.0 + 0.37 / (2 * n + 1))  # not a whole number
    grid = make_grid((0.0, 0.0), (length, 1.0), 2 * h, (0,) if periodic else (),
                     cells_per_support=n, skin=skin * h)
    assert grid.cell_size[1] == pytest.approx(edge, rel=1e-12)
    assert grid.cell_size[0] >= edge * (1 - 1e-12)
    assert grid.reach == n


def test_the_rule_keeps_a_table_up_to_half_the_skin():
    assert keeps_table(0.05, 0.1)
    assert keeps_table(0.0, 0.1)
    assert not keeps_table(0.0500001, 0.1)
    assert not keeps_table(0.0, 0.0)  # no skin: rebuilt every step
    assert not keeps_table(math.nan, 0.1)
    assert not keeps_table(math.inf, 0.1)


def test_largest_displacement_skips_lost_and_sees_particles_leave_the_grid():
    grid = make_grid((0.0, 0.0), (1.0, 1.0), 0.1, skin=0.01)
    built = np.array([[0.5, 0.5], [0.2, 0.2], [0.7, 0.1]])
    kind = np.array([FLUID, FLUID, LOST], np.int8)
    now = built + np.array([[0.03, 0.04], [0.0, -0.01], [5.0, 5.0]])
    assert largest_displacement(now, built, kind, grid) == pytest.approx(0.05)
    now[1] = (0.2, -0.001)  # out of the grid by a millimetre
    assert largest_displacement(now, built, kind, grid) == math.inf
    now[1] = (math.nan, 0.2)
    assert largest_displacement(now, built, kind, grid) == math.inf


def _kept_table_pairs(built, now, support, skin, n, dim):
    """The pairs a table built at `built` lists for the particles at `now`."""
    grid = make_grid(np.zeros(dim), np.ones(dim), support, (), n, skin)
    count = len(built)
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell = np.full(count, -1, np.int64)
    cell_of = np.full(count, -1, np.int64)
    build_table(built, np.full(count, FLUID, np.int8), grid, head, next_in_cell, cell_of)
    return table_pairs(now, grid, head, next_in_cell, cell_of)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, MAX_CELLS_PER_SUPPORT),
       dim=st.sampled_from([2, 3]), skin=st.floats(0.02, MAX_TABLE_SKIN))
def test_a_table_lists_every_pair_after_moves_of_up_to_half_the_skin(seed, n, dim, skin):
    """Each particle moved by up to s/2 in its own direction (neighbours moving apart or
    together by up to s): the table of the old positions still lists exactly the pairs
    inside the support."""
    rng = np.random.default_rng(seed)
    h = 0.05
    built = rng.uniform(0.15, 0.85, (300 if dim == 2 else 600, dim))
    step = rng.normal(size=built.shape)
    step *= (0.5 * skin * h * rng.uniform(0.0, 1.0, (len(built), 1))
             / np.linalg.norm(step, axis=1, keepdims=True))
    now = built + step
    exact = brute_force_pairs(now, np.ones(len(now), np.bool_), np.zeros(dim, np.int8),
                              np.ones(dim), 2 * h)
    kept = _kept_table_pairs(built, now, 2 * h, skin * h, n, dim)
    assert np.array_equal(_sorted(kept), _sorted(exact))


def test_moves_beyond_half_the_skin_can_lose_a_pair():
    """Why the rule is s/2: two particles just over 2h + s apart at the build, in cells a
    stencil apart, each moving s/2 and a little more towards the other, end inside the
    support, and the table of the old positions misses them."""
    h, skin = 0.05, 0.01
    edge = 2 * h + skin
    gap = 1e-4
    built = np.array([[edge - gap, 0.5], [2 * edge + gap, 0.5]])  # in cells 0 and 2
    towards = 0.5 * skin + 2 * gap
    now = built + np.array([[towards, 0.0], [-towards, 0.0]])
    assert np.linalg.norm(now[1] - now[0]) < 2 * h
    assert len(_kept_table_pairs(built, now, 2 * h, skin, 1, 2)) == 0
    assert not keeps_table(largest_displacement(now, built, np.full(2, FLUID, np.int8),
                                                make_grid((0, 0), (1, 1), 2 * h, (), 1, skin)),
                           skin)


@pytest.mark.parametrize("integrator", ["verlet-dualsphysics", "verlet", "predictor-corrector"])
def test_a_kept_table_lists_every_pair_inside_the_support_at_every_step(integrator):
    """The guarantee itself: after every step's table call, the pairs the table finds are
    exactly the brute-force pairs of the positions as they stand, kept table or not."""
    scene = cases.get("dam-break", 2, dx=0.012, table_skin=0.2, integrator=integrator,
                      cells_per_support=2)
    sim = twinsph.Simulation(scene, backend="reference")
    backend = sim.backend
    kept = 0
    for _ in range(120):
        builds = backend.table_builds
        sim.step()
        kept += backend.table_builds == builds
        x = backend.particles.x
        active = backend.particles.kind != LOST
        exact = brute_force_pairs(x, active, backend.grid.periodic, backend.grid.box_length,
                                  backend.grid.support)
        assert np.array_equal(_sorted(backend.neighbour_pairs()), _sorted(exact))
    assert kept > 60  # most steps kept their table


@pytest.mark.parametrize("name, dim, params, steps", [
    ("dam-break", 2, {"dx": 0.01}, 150),
    ("dam-break", 3, {"dx": 0.035, "cells_per_support": 2}, 150),
    # periodic: positions wrap at the rebuilds. Fewer steps: this flow's round-off grows
    # about fivefold every 50 steps whatever the table (1e-15 m after 50, 3e-11 after 150)
    ("taylor-green", 2, {"dx": 0.05}, 60),
])
def test_runs_with_a_skin_match_runs_that_rebuild_every_step(name, dim, params, steps):
    """The same neighbours, summed in another cell order: equal to round-off, with a table
    built on a fraction of the steps."""
    ends, builds = [], []
    for skin in (0.0, 0.25):
        sim = twinsph.Simulation(cases.get(name, dim, table_skin=skin, **params),
                                 backend="reference")
        sim.run(10.0, progress=False, max_steps=steps)
        ends.append(sim.backend.state()[0].x)
        builds.append(sim.backend.table_builds)
    assert builds[0] == steps + 1  # one at set-up, one a step
    assert builds[1] < (steps + 1) / 3
    scale = float(np.abs(ends[0]).max())
    assert np.abs(ends[1] - ends[0]).max() < 1e-11 * scale


def test_a_particle_leaving_the_grid_forces_a_rebuild_and_is_dropped_as_without_a_skin():
    lost = []
    for skin in (0.0, 0.3):
        scene = cases.get("dam-break", 2, dx=0.02, table_skin=skin, on_leave="drop")
        sim = twinsph.Simulation(scene, backend="reference")
        pt = sim.backend.particles
        lone = np.flatnonzero(pt.kind == FLUID)[-1]
        lo, hi = sim.domain
        # alone near the top of the domain, out through it within a few steps
        pt.x[lone] = (0.5 * (lo[0] + hi[0]), hi[1] - 0.01)
        pt.v[lone] = (0.0, 20.0)
        sim.run(10.0, progress=False, max_steps=40)
        lost.append(sim.backend.lost)
    assert lost == [1, 1]


def test_restart_with_a_skin_is_bit_identical(tmp_path):
    """The checkpoint holds the positions the table was built from, so the restarted run
    lists the particles under the same cells and sums in the same order."""
    scene = cases.get("dam-break", 2, dx=0.015, table_skin=0.3,
                      integrator="verlet-dualsphysics")
    whole = twinsph.Simulation(scene, backend="reference")
    whole.run(10.0, progress=False, max_steps=80)
    first = twinsph.Simulation(scene, backend="reference")
    first.run(10.0, progress=False, max_steps=43)
    builds = first.backend.table_builds
    first.step()
    assert first.backend.table_builds == builds  # the checkpoint falls on a kept table
    path = write_checkpoint(tmp_path / "checkpoint.npz", first)
    second = twinsph.Simulation.from_checkpoint(path)
    second.run(10.0, progress=False, max_steps=36)
    a, b = whole.backend.state()[0], second.backend.state()[0]
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
    assert np.array_equal(a.rho, b.rho)


def test_the_multi_core_path_with_a_skin_is_bit_identical_to_the_reference():
    scene = cases.get("dam-break", 2, dx=0.012, table_skin=0.2)
    ref = twinsph.Simulation(scene, backend="reference")
    par = twinsph.Simulation(scene, backend="parallel")
    for sim in (ref, par):
        sim.run(10.0, progress=False, max_steps=90)
    assert ref.backend.table_builds == par.backend.table_builds < 45
    assert np.array_equal(ref.backend.state()[0].x, par.backend.state()[0].x)


@pytest.mark.parametrize("value", [-0.1, 0.31, math.nan, math.inf, None, "wide"])
def test_bad_table_skin_is_refused_naming_it(value):
    with pytest.raises(ValueError, match="table_skin"):
        cases.get("dam-break", 2, dx=0.02, table_skin=value)
