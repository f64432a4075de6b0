"""build_table: the cell grid and its linked lists (the poster's serial hash table).

The domain is cut into cells no smaller than the kernel support 2h, so every neighbour of a
particle lies in its own cell or one of the 3^d around it (or cells of 2h/n and the
(2n + 1)^d around it: twinsph/grid.py). A particle's cell hash is the
index of its cell in the table, hash = (c_x * n_y + c_y) * n_z + c_z. Each cell holds a
linked list: `head[hash]` is the first particle in the cell (-1 if empty) and
`next_in_cell[i]` the particle after i (-1 at the end). Lists are built so that they run in
ascending particle index, the order the GPU's stable sort by hash gives too.

With a table skin (twinsph/grid.py) the lists are kept from step to step while no particle
has moved more than half the skin since they were built (`largest_displacement`):
`cell_of` then holds the cell each particle was listed under, not the one it is in now.
"""

import numpy as np
from numba import njit

from ..grid import MAX_CELLS_PER_SUPPORT, Grid, make_grid, n_cells  # noqa: F401  (re-exported)
from ..particles import LOST
from .arrays import Scratch
from .periodic import pair_vector

#: The most cells a stencil holds: (2n + 1)^3 at the largest cells_per_support n.
MAX_NEIGHBOUR_CELLS = (2 * MAX_CELLS_PER_SUPPORT + 1) ** 3


@njit(cache=True)
def cell_hash_of(x, i, grid):
    """Hash of the cell holding particle i, or -1 if it lies outside the grid."""
    dim = x.shape[1]
    hash_ = 0
    for k in range(dim):
        s = (x[i, k] - grid.lo[k]) / grid.cell_size[k]
        if not (s >= 0.0 and s < grid.shape[k]):  # also catches NaN
            return -1
        hash_ = hash_ * grid.shape[k] + int(s)
    return hash_


@njit(cache=True)
def build_table(x, kind, grid, head, next_in_cell, cell_of):
    """Fill the linked lists; returns how many active particles lie outside the grid.

    x (N, d) positions, kind (N,) int8; outputs head (n_cells,), next_in_cell (N,),
    cell_of (N,) hash of each particle's cell (-1: outside the grid, or lost).
    """
    head[:] = -1
    outside = 0
    for i in range(x.shape[0] - 1, -1, -1):  # backwards, so each list runs in index order
        next_in_cell[i] = -1
        if kind[i] == LOST:
            cell_of[i] = -1
            continue
        h = cell_hash_of(x, i, grid)
        cell_of[i] = h
        if h < 0:
            outside += 1
            continue
        next_in_cell[i] = head[h]
        head[h] = i
    return outside


@njit(cache=True)
def largest_displacement(x, x_built, kind, grid):
    """The farthest an active particle has moved since the table was built [m] (x_built:
    the positions then), or inf if one now lies outside the grid or is not finite: the
    table must then be rebuilt, whatever the skin (twinsph/grid.py keeps_table)."""
    dim = x.shape[1]
    largest2 = 0.0
    for i in range(x.shape[0]):
        if kind[i] == LOST:
            continue
        if cell_hash_of(x, i, grid) < 0:
            return np.inf
        d2 = 0.0
        for k in range(dim):
            d = x[i, k] - x_built[i, k]
            d2 += d * d
        largest2 = max(largest2, d2)
    return np.sqrt(largest2)


@njit(cache=True, inline="always")
def neighbour_cells(hash_, grid, out):
    """The hashes of the (2n + 1)^d cells around cell `hash_` (n = grid.reach, the
    cells_per_support of twinsph/grid.py; wrapped on periodic axes) into `out`; returns how
    many there are. Order: offsets -n..n per axis, first axis slowest."""
    reach = grid.reach
    shape = grid.shape
    periodic = grid.periodic
    dim = shape.shape[0]
    nz = shape[2] if dim == 3 else 1
    cz0 = hash_ % nz
    rest = hash_ // nz
    cy0 = rest % shape[1]
    cx0 = rest // shape[1]
    count = 0
    for ox in range(-reach, reach + 1):
        cx = cx0 + ox
        if periodic[0]:
            cx %= shape[0]
        elif cx < 0 or cx >= shape[0]:
            continue
        for oy in range(-reach, reach + 1):
            cy = cy0 + oy
            if periodic[1]:
                cy %= shape[1]
            elif cy < 0 or cy >= shape[1]:
                continue
            if dim == 2:
                out[count] = cx * shape[1] + cy
                count += 1
                continue
            for oz in range(-reach, reach + 1):
                cz = cz0 + oz
                if periodic[2]:
                    cz %= nz
                elif cz < 0 or cz >= nz:
                    continue
                out[count] = (cx * shape[1] + cy) * nz + cz
                count += 1
    return count


@njit(cache=True)
def new_scratch(dim):
    """A walk's working arrays (reference/arrays.py Scratch) for dimension `dim`."""
    return Scratch(np.empty(MAX_NEIGHBOUR_CELLS, np.int64), np.empty(dim), np.empty(dim),
                   np.empty(dim), np.empty(dim))


@njit(cache=True)
def count_candidates(x, grid, head, next_in_cell, cell_of):
    """Candidate pairs the table examines per particle (all particles in the stencil's cells)."""
    out = np.zeros(x.shape[0], np.int64)
    cells = np.empty(MAX_NEIGHBOUR_CELLS, np.int64)
    for a in range(x.shape[0]):
        if cell_of[a] < 0:
            continue
        n_near = neighbour_cells(cell_of[a], grid, cells)
        for c in range(n_near):
            b = head[cells[c]]
            while b >= 0:
                out[a] += 1
                b = next_in_cell[b]
    return out


@njit(cache=True)
def table_pairs(x, grid, head, next_in_cell, cell_of):
    """All ordered pairs (a, b), a != b, with r_ab < support, found through the table: (P, 2)."""
    cells = np.empty(MAX_NEIGHBOUR_CELLS, np.int64)
    rab = np.empty(x.shape[1])
    support2 = grid.support * grid.support
    periodic = grid.periodic
    box_length = grid.box_length
    count = 0
    for sweep in range(2):
        if sweep == 1:
            pairs = np.empty((count, 2), np.int64)
            count = 0
        for a in range(x.shape[0]):
            if cell_of[a] < 0:
                continue
            n_near = neighbour_cells(cell_of[a], grid, cells)
            for c in range(n_near):
                b = head[cells[c]]
                while b >= 0:
                    if b != a:
                        r2 = pair_vector(x, a, b, periodic, box_length, rab)
                        if r2 < support2:
                            if sweep == 1:
                                pairs[count, 0] = a
                                pairs[count, 1] = b
                            count += 1
                    b = next_in_cell[b]
    return pairs


@njit(cache=True)
def brute_force_pairs(x, active, periodic, box_length, support):
    """All ordered pairs (a, b), a != b, with r_ab < support by checking every pair (tests)."""
    n = x.shape[0]
    rab = np.empty(x.shape[1])
    support2 = support * support
    count = 0
    for sweep in range(2):
        if sweep == 1:
            pairs = np.empty((count, 2), np.int64)
            count = 0
        for a in range(n):
            if not active[a]:
                continue
            for b in range(n):
                if b == a or not active[b]:
                    continue
                if pair_vector(x, a, b, periodic, box_length, rab) < support2:
                    if sweep == 1:
                        pairs[count, 0] = a
                        pairs[count, 1] = b
                    count += 1
    return pairs
