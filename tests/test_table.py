"""The linked-list cell table finds exactly the neighbour pairs brute force finds, in O(N)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from twinsph.grid import MAX_CELLS_PER_SUPPORT
from twinsph.particles import FLUID, LOST
from twinsph.reference.table import (
    MAX_NEIGHBOUR_CELLS,
    brute_force_pairs,
    build_table,
    count_candidates,
    make_grid,
    n_cells,
    neighbour_cells,
    table_pairs,
)


def _table(x, lo, hi, support, periodic_axes=(), kind=None, cells_per_support=1):
    """Grid and filled linked lists for points x (n, d)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    n = len(x)
    grid = make_grid(lo, hi, support, periodic_axes, cells_per_support)
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell = np.full(n, -1, np.int64)
    cell_of = np.full(n, -1, np.int64)
    if kind is None:
        kind = np.full(n, FLUID, np.int8)
    outside = build_table(x, kind, grid, head, next_in_cell, cell_of)
    return grid, head, next_in_cell, cell_of, outside


def _sorted_pairs(pairs: np.ndarray) -> np.ndarray:
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _numpy_pairs(x, periodic, box_length, support) -> np.ndarray:
    """Independent all-pairs search: minimum image on periodic axes, r < support."""
    d = x[:, None, :] - x[None, :, :]
    for axis in range(x.shape[1]):
        if periodic[axis]:
            length = box_length[axis]
            d[..., axis] -= length * np.floor(d[..., axis] / length + 0.5)
    r2 = np.sum(d * d, axis=-1)
    np.fill_diagonal(r2, np.inf)
    a, b = np.nonzero(r2 < support * support)
    return _sorted_pairs(np.stack([a, b], axis=1))


def _assert_table_matches_brute_force(x, lo, hi, support, periodic_axes, cells_per_support=1):
    grid, head, next_in_cell, cell_of, outside = _table(
        x, lo, hi, support, periodic_axes, cells_per_support=cells_per_support)
    assert outside == 0
    found = _sorted_pairs(table_pairs(x, grid, head, next_in_cell, cell_of))
    brute = _sorted_pairs(
        brute_force_pairs(x, cell_of >= 0, grid.periodic, grid.box_length, support)
    )
    assert found.shape == brute.shape
    assert np.array_equal(found, brute)
    return grid, found


def _random_points(rng, n, lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x = lo + rng.random((n, len(lo))) * (hi - lo)
    return np.minimum(x, np.nextafter(hi, lo))  # [lo, hi)


# ------------------------------------------------------------------ random point sets
CASES = [
    # dim, periodic axes, seed
    (2, (), 1),
    (2, (0,), 2),
    (2, (1,), 3),
    (2, (0, 1), 4),
    (3, (), 5),
    (3, (2,), 6),
    (3, (0, 2), 7),
    (3, (0, 1, 2), 8),
]


@pytest.mark.parametrize("cells_per_support", range(1, MAX_CELLS_PER_SUPPORT + 1))
@pytest.mark.parametrize("dim, periodic_axes, seed", CASES)
def test_table_pairs_equal_brute_force_pairs_on_random_points(dim, periodic_axes, seed,
                                                              cells_per_support):
    rng = np.random.default_rng(seed)
    support = 0.1
    lo = np.array([0.0, -0.2, 0.3][:dim])
    # a length that is not a whole number of supports on every axis
    hi = lo + np.array([0.53, 0.41, 0.37][:dim])
    n = 600 if dim == 2 else 1200
    x = _random_points(rng, n, lo, hi)
    grid, found = _assert_table_matches_brute_force(x, lo, hi, support, periodic_axes,
                                                    cells_per_support)
    assert len(found) > n  # the comparison is not vacuous
    if periodic_axes:
        # some pairs reach across a periodic face
        d = np.abs(x[found[:, 0]] - x[found[:, 1]])
        assert (d[:, list(periodic_axes)] > support).any()


@pytest.mark.parametrize("dim, periodic_axes, seed", CASES)
def test_brute_force_oracle_agrees_with_numpy_minimum_image(dim, periodic_axes, seed):
    rng = np.random.default_rng(100 + seed)
    support = 0.1
    lo = np.zeros(dim)
    hi = np.array([0.47, 0.35, 0.33][:dim])
    x = _random_points(rng, 300, lo, hi)
    grid = make_grid(lo, hi, support, periodic_axes)
    active = np.ones(len(x), dtype=np.bool_)
    brute = _sorted_pairs(brute_force_pairs(x, active, grid.periodic, grid.box_length, support))
    assert np.array_equal(brute, _numpy_pairs(x, grid.periodic, grid.box_length, support))


@settings(max_examples=40, deadline=None)
@given(
    dim=st.sampled_from([2, 3]),
    n=st.integers(min_value=0, max_value=150),
    periodic_mask=st.integers(min_value=0, max_value=7),
    cells=st.lists(st.integers(min_value=3, max_value=6), min_size=3, max_size=3),
    stretch=st.floats(min_value=0.0, max_value=0.99),
    seed=st.integers(min_value=0, max_value=2**32 - 1),
    cells_per_support=st.integers(min_value=1, max_value=MAX_CELLS_PER_SUPPORT),
)
def test_table_pairs_equal_brute_force_pairs_property(dim, n, periodic_mask, cells, stretch, seed,
                                                      cells_per_support):
    rng = np.random.default_rng(seed)
    support = 0.05
    periodic_axes = tuple(a for a in range(dim) if periodic_mask >> a & 1)
    lo = rng.uniform(-1.0, 1.0, dim)
    hi = lo + (np.array(cells[:dim]) + stretch) * support
    x = _random_points(rng, n, lo, hi)
    _assert_table_matches_brute_force(x, lo, hi, support, periodic_axes, cells_per_support)


# ------------------------------------------------------------------ lattices
@pytest.mark.parametrize("periodic_axes", [(), (0,), (0, 1)])
@pytest.mark.parametrize("spacing_over_support", [0.5, 1.0 / 3.0, 1.0])
def test_table_pairs_equal_brute_force_on_lattice_with_points_on_cell_faces_2d(
    periodic_axes, spacing_over_support
):
    support = 0.1
    count = 3 * round(1 / spacing_over_support) * 2  # a whole number of cells per axis
    spacing = support * spacing_over_support
    lo = np.array([0.0, 0.0])
    hi = lo + count * spacing
    axis = lo[0] + np.arange(count) * spacing  # points on the cell faces k * support
    x = np.stack([g.ravel() for g in np.meshgrid(axis, axis, indexing="ij")], axis=1)
    _, found = _assert_table_matches_brute_force(x, lo, hi, support, periodic_axes)
    assert len(found) > 0


@pytest.mark.parametrize("periodic_axes", [(), (1,), (0, 1, 2)])
def test_table_pairs_equal_brute_force_on_lattice_with_points_on_cell_faces_3d(
    periodic_axes,
):
    support = 0.1
    spacing = 0.05
    count = 12
    lo = np.array([0.2, -0.3, 0.0])
    hi = lo + count * spacing
    axes = [lo[k] + np.arange(count) * spacing for k in range(3)]
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    _, found = _assert_table_matches_brute_force(x, lo, hi, support, periodic_axes)
    assert len(found) > 0


# ------------------------------------------------------------------ table structure
def test_particles_outside_the_grid_get_no_cell_and_are_counted():
    lo, hi, support = np.zeros(2), np.array([0.5, 0.5]), 0.1
    x = np.array(
        [
            [0.25, 0.25],  # inside
            [-0.01, 0.25],  # below lo
            [0.25, 0.5 + 1e-9],  # above hi: the grid ends at 5 cells = 0.5
            [np.nan, 0.1],  # not a number
            [0.05, 0.45],  # inside
            [0.3, -1.0],  # below lo
        ]
    )
    kind = np.full(len(x), FLUID, np.int8)
    grid, head, next_in_cell, cell_of, outside = _table(x, lo, hi, support, kind=kind)
    assert outside == 4
    assert np.array_equal(cell_of < 0, [False, True, True, True, False, True])
    listed = _walk(head, next_in_cell)
    assert sorted(i for members in listed.values() for i in members) == [0, 4]


def test_lost_particles_get_no_cell_and_are_not_counted_outside():
    lo, hi, support = np.zeros(2), np.array([0.5, 0.5]), 0.1
    x = np.array([[0.25, 0.25], [0.1, 0.1], [-5.0, 0.0]])
    kind = np.array([FLUID, LOST, LOST], np.int8)
    grid, head, next_in_cell, cell_of, outside = _table(x, lo, hi, support, kind=kind)
    assert outside == 0
    assert np.array_equal(cell_of, [cell_of[0], -1, -1]) and cell_of[0] >= 0
    assert sorted(i for m in _walk(head, next_in_cell).values() for i in m) == [0]


def _walk(head, next_in_cell) -> dict[int, list[int]]:
    """The members of every non-empty cell, in list order."""
    out = {}
    for cell in np.flatnonzero(head >= 0):
        members, i = [], head[cell]
        while i >= 0:
            members.append(int(i))
            i = next_in_cell[i]
            assert len(members) <= len(next_in_cell), "cycle in a linked list"
        out[int(cell)] = members
    return out


@pytest.mark.parametrize("dim", [2, 3])
def test_each_linked_list_runs_in_ascending_index_order_and_holds_its_cell(dim):
    rng = np.random.default_rng(11 + dim)
    lo, hi, support = np.zeros(dim), np.full(dim, 0.4), 0.1
    x = _random_points(rng, 500, lo, hi)
    grid, head, next_in_cell, cell_of, _ = _table(x, lo, hi, support)
    lists = _walk(head, next_in_cell)
    for cell, members in lists.items():
        assert members == sorted(members)
        assert np.all(cell_of[members] == cell)
    every = sorted(i for members in lists.values() for i in members)
    assert every == list(range(len(x)))  # each particle in exactly one list


def test_cell_hash_is_row_major_over_x_y_z_3d():
    rng = np.random.default_rng(21)
    lo = np.array([-0.1, 0.2, 0.05])
    hi = lo + np.array([0.55, 0.33, 0.71])  # nx, ny, nz = 6, 4, 8 cells
    support = 0.1
    x = _random_points(rng, 800, lo, hi)
    grid, head, next_in_cell, cell_of, _ = _table(x, lo, hi, support)
    nx, ny, nz = (int(s) for s in grid.shape)
    assert (nx, ny, nz) == (6, 4, 8)
    c = np.floor((x - lo) / grid.cell_size).astype(np.int64)
    assert np.array_equal(cell_of, (c[:, 0] * ny + c[:, 1]) * nz + c[:, 2])


def test_cell_hash_is_row_major_over_x_y_2d_periodic():
    rng = np.random.default_rng(22)
    lo = np.array([0.0, 0.0])
    hi = np.array([0.35, 0.62])  # periodic x: 3 cells of 0.35/3; free y: 7 cells of 0.1
    support = 0.1
    x = _random_points(rng, 400, lo, hi)
    grid, head, next_in_cell, cell_of, _ = _table(x, lo, hi, support, periodic_axes=(0,))
    nx, ny = (int(s) for s in grid.shape)
    assert (nx, ny) == (3, 7)
    c = np.floor((x - lo) / grid.cell_size).astype(np.int64)
    assert np.array_equal(cell_of, c[:, 0] * ny + c[:, 1])


@pytest.mark.parametrize("dim, cells_per_support", [(2, 1), (3, 1), (2, 2), (3, 2), (2, 3)])
def test_neighbour_cells_are_the_cells_around_wrapped_on_periodic_axes(dim, cells_per_support):
    """The (2n + 1)^d cells around each cell, n = cells_per_support, each once."""
    reach = cells_per_support
    lo = np.zeros(dim)
    hi = np.array([0.4, 0.3, 0.5][:dim])  # 4 x 3 x 5 supports, free or periodic
    for periodic_axes in [(), tuple(range(dim)), (0,)]:
        grid = make_grid(lo, hi, 0.1, periodic_axes, cells_per_support)
        assert grid.reach == reach
        shape = tuple(int(s) for s in grid.shape)
        assert min(shape) >= 2 * reach + 1 and n_cells(grid) == np.prod(shape)
        out = np.empty(MAX_NEIGHBOUR_CELLS, np.int64)
        for centre in itertools.product(*[range(s) for s in shape]):
            h = int(np.ravel_multi_index(centre, shape))
            count = neighbour_cells(h, grid, out)
            expected = []
            for offset in itertools.product(range(-reach, reach + 1), repeat=dim):
                c = [centre[k] + offset[k] for k in range(dim)]
                for k in range(dim):
                    if k in periodic_axes:
                        c[k] %= shape[k]
                if all(0 <= c[k] < shape[k] for k in range(dim)):
                    expected.append(int(np.ravel_multi_index(c, shape)))
            # in the stencil's order (first axis slowest), each cell once
            assert out[:count].tolist() == expected
            assert len(set(expected)) == len(expected)


@settings(max_examples=200, deadline=None)
@given(
    cells_per_support=st.integers(min_value=1, max_value=MAX_CELLS_PER_SUPPORT),
    length_over_support=st.floats(min_value=0.05, max_value=40.0),
    support=st.floats(min_value=1e-4, max_value=10.0),
    periodic=st.booleans(),
)
# three cells of edge support, whose length rounds to just below 3 edges
@example(cells_per_support=1, length_over_support=3.0, support=1.3400781496404615,
         periodic=True)
def test_grid_cells_are_no_smaller_than_the_support_over_their_reach(cells_per_support,
                                                                     length_over_support,
                                                                     support, periodic):
    """Cells of at least 2h/n on free and on periodic axes of any length, n the grid's reach
    (cells_per_support), so the (2n + 1)^d stencil holds every neighbour."""
    length = length_over_support * support
    # whole cells on the axis, with make_grid's 1e-12 allowance for lengths that are a
    # multiple of the cell edge up to rounding (3.0 * support / support = 2.9999999999999996)
    cells = math.floor(length / (support / cells_per_support) + 1e-12)
    if periodic and cells < 2 * cells_per_support + 1:
        with pytest.raises(ValueError, match="periodic axis 0"):
            make_grid([0.0, 0.0], [length, length], support, (0,), cells_per_support)
        return
    grid = make_grid([0.0, 0.0], [length, length], support, (0,) if periodic else (),
                     cells_per_support)
    assert grid.cell_size[0] >= support / cells_per_support * (1 - 1e-12)
    assert grid.reach == cells_per_support


@pytest.mark.parametrize("value", [0, 4, -1])
def test_make_grid_rejects_cells_per_support_out_of_range(value):
    with pytest.raises(ValueError, match=f"cells_per_support {value}"):
        make_grid([0.0, 0.0], [1.0, 1.0], 0.1, (), value)


def test_smaller_cells_test_fewer_candidates_for_the_same_pairs():
    """Cells of 2h/2 and 2h/3 find the same pairs as cells of 2h from fewer candidates, in
    the ratio of the stencils' areas: 9 (2h)^2 against 25 h^2 and 49 (2h/3)^2."""
    support = 0.1
    count = 60
    spacing = support / 3.0
    axis = (np.arange(count) + 0.5) * spacing
    x = np.stack([g.ravel() for g in np.meshgrid(axis, axis, indexing="ij")], axis=1)
    lo, hi = np.zeros(2), np.full(2, count * spacing)
    means = {}
    for n in (1, 2, 3):
        grid, head, next_in_cell, cell_of, _ = _table(x, lo, hi, support, (0, 1),
                                                      cells_per_support=n)
        pairs = _sorted_pairs(table_pairs(x, grid, head, next_in_cell, cell_of))
        if n == 1:
            first = pairs
        assert np.array_equal(pairs, first)
        means[n] = count_candidates(x, grid, head, next_in_cell, cell_of).mean()
    assert means[2] / means[1] == pytest.approx(25 / 36, rel=0.02)
    assert means[3] / means[1] == pytest.approx(49 / 81, rel=0.02)


# ------------------------------------------------------------------ O(N), counted
def _periodic_lattice(dim, cells_per_axis, per_cell_per_axis, support):
    """A fully periodic lattice: box of `cells_per_axis` cells of edge `support`, particles
    at cell-centred lattice points, `per_cell_per_axis` of them per cell per axis."""
    spacing = support / per_cell_per_axis
    count = cells_per_axis * per_cell_per_axis
    axis = (np.arange(count) + 0.5) * spacing
    x = np.stack([g.ravel() for g in np.meshgrid(*[axis] * dim, indexing="ij")], axis=1)
    hi = np.full(dim, cells_per_axis * support)
    return x, np.zeros(dim), hi


def _numpy_candidates(x, grid):
    """Particles in the 3^d cells around each particle's cell (fully periodic grid)."""
    shape = tuple(int(s) for s in grid.shape)
    cell = np.floor((x - grid.lo) / grid.cell_size).astype(np.int64)
    occupancy = np.zeros(shape, np.int64)
    np.add.at(occupancy, tuple(cell.T), 1)
    around = np.zeros(shape, np.int64)
    for offset in itertools.product((-1, 0, 1), repeat=len(shape)):
        around += np.roll(occupancy, offset, axis=tuple(range(len(shape))))
    return around[tuple(cell.T)]


def _mean_candidates(dim, cells_per_axis, per_cell_per_axis=3):
    support = 0.1
    x, lo, hi = _periodic_lattice(dim, cells_per_axis, per_cell_per_axis, support)
    grid, head, next_in_cell, cell_of, outside = _table(
        x, lo, hi, support, periodic_axes=tuple(range(dim))
    )
    assert outside == 0
    candidates = count_candidates(x, grid, head, next_in_cell, cell_of)
    assert np.array_equal(candidates, _numpy_candidates(x, grid))
    return len(x), float(candidates.mean())


def _assert_linear(sizes_means):
    sizes = np.array([n for n, _ in sizes_means], float)
    means = np.array([m for _, m in sizes_means])
    assert sizes.max() / sizes.min() > 50  # about 1e3 to 1e5 particles
    # the table's work per particle does not grow with N ...
    assert (means.max() - means.min()) / means.mean() < 0.01
    # ... while brute force examines N - 1 candidates per particle
    brute = sizes - 1
    ratio = brute / means
    assert np.all(np.diff(ratio) > 0)
    assert ratio[-1] / ratio[0] == pytest.approx(brute[-1] / brute[0], rel=0.01)
    assert ratio[-1] > 100


def test_candidates_per_particle_do_not_grow_with_n_on_periodic_lattices_2d():
    # 3 x 3 particles per cell; N = (3 k)^2 from 1089 to 99225
    _assert_linear([_mean_candidates(2, k) for k in (11, 25, 50, 105)])


def test_candidates_per_particle_do_not_grow_with_n_on_periodic_lattices_3d():
    # 2 x 2 x 2 particles per cell; N = (2 k)^3 from 1000 to 97336
    _assert_linear([_mean_candidates(3, k, per_cell_per_axis=2) for k in (5, 10, 18, 23)])


def test_wrap_into_box_never_puts_a_position_on_the_far_face():
    """Just below lo, lo + (x - lo) mod L rounds to hi itself, which has no cell: the wrap
    takes lo, the same point on a periodic axis (the GPU kernel does the same in float32)."""
    from twinsph.reference.periodic import wrap_into_box

    lo, length = np.array([0.0, -0.5]), np.array([1.0, 1.0])
    x = np.array([[-1e-20, 0.25], [0.5, -0.5 - 1e-20], [1.25, 0.75]])
    wrap_into_box(x, np.array([True, True]), lo, length)
    assert np.all(x >= lo) and np.all(x < lo + length), x
    assert x[0, 0] == 0.0 and x[1, 1] == -0.5
    assert x[2].tolist() == [0.25, -0.25]


