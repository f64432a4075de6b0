"""The cell grid both backends hash particles into: cells no smaller than the support 2h.

A periodic axis is cut into a whole number of cells (at least 3, so that the 3^d cells
around a cell are distinct); a free axis is covered by cells of exactly the support.
"""

import math
from typing import NamedTuple

import numpy as np


class Grid(NamedTuple):
    lo: np.ndarray  # (d,) lower corner of the domain [m]
    cell_size: np.ndarray  # (d,) cell edge per axis [m], >= support
    shape: np.ndarray  # (d,) int64 cells per axis
    periodic: np.ndarray  # (d,) int8, 1 on periodic axes
    box_length: np.ndarray  # (d,) domain extent per axis [m]
    support: float  # interaction radius 2h [m]


def make_grid(lo, hi, support: float, periodic_axes=()) -> Grid:
    """Cells of edge >= support over [lo, hi]; a periodic axis is cut into whole cells."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    dim = len(lo)
    length = hi - lo
    shape = np.zeros(dim, np.int64)
    cell = np.zeros(dim)
    periodic = np.zeros(dim, np.int8)
    for axis in range(dim):
        if axis in periodic_axes:
            count = int(math.floor(length[axis] / support + 1e-12))
            if count < 3:
                raise ValueError(
                    f"domain length {float(length[axis])!r} on periodic axis {axis} is not "
                    f"valid: expected at least 3 kernel supports (3 x {float(support)!r} m)"
                )
            periodic[axis] = 1
            shape[axis] = count
            cell[axis] = length[axis] / count
        else:
            shape[axis] = max(1, int(math.ceil(length[axis] / support)))
            cell[axis] = support
    return Grid(lo, cell, shape, periodic, length, float(support))


def n_cells(grid: Grid) -> int:
    return int(np.prod(grid.shape))
