"""The cell grid both backends hash particles into: cells of the support 2h, or of 2h/n.

With `cells_per_support` n = 1 (the default) every neighbour of a particle lies in its own
cell or one of the 3^d around it; with cells of 2h/n, in the (2n + 1)^d around it. Smaller
cells test fewer candidates that lie outside the support: the stencil spans
(2n + 1)^d (2h/n)^d, in units of (2h)^d 9 (2D) and 27 (3D) at n = 1, 6.25 and 15.6 at n = 2
(cells of h, as DualSPHysics's cell mode h). They cost more cells to read.

A periodic axis is cut into a whole number of cells (at least 2n + 1, so that the cells of a
stencil are distinct); a free axis is covered by cells of exactly 2h/n.

A table skin s (`table_skin`, in units of h) widens the cells to (2h + s)/n, so that a table
stays valid while the particles move: it lists each particle under the cell it was in when
the table was built, and while no particle has moved more than s/2 since then, every pair
closer than 2h now was closer than 2h + s then, inside the stencil of either one's listed
cell (the rule of a Verlet list's skin, `keeps_table`). The backends then rebuild the table
only when some particle has moved that far, not every step.
"""

import math
from typing import NamedTuple

import numpy as np

#: The largest cells_per_support the tables take (a 7^d stencil).
MAX_CELLS_PER_SUPPORT = 3
#: The largest table skin [h]: wider cells test more candidates than the rebuilds they save
#: are worth (docs/decisions.md, *The table skin*).
MAX_TABLE_SKIN = 0.3


class Grid(NamedTuple):
    lo: np.ndarray  # (d,) lower corner of the domain [m]
    cell_size: np.ndarray  # (d,) cell edge per axis [m], >= (support + skin) / cells_per_support
    shape: np.ndarray  # (d,) int64 cells per axis
    periodic: np.ndarray  # (d,) int8, 1 on periodic axes
    box_length: np.ndarray  # (d,) domain extent per axis [m]
    support: float  # interaction radius 2h [m]
    reach: int  # cells_per_support n: the stencil reaches n cells each way, (2n + 1)^d cells


def make_grid(lo, hi, support: float, periodic_axes=(), cells_per_support: int = 1,
              skin: float = 0.0) -> Grid:
    """Cells of edge >= (support + skin) / cells_per_support over [lo, hi]; a periodic axis
    is cut into whole cells. `skin` [m]: the table skin (module docstring)."""
    if cells_per_support not in range(1, MAX_CELLS_PER_SUPPORT + 1):
        raise ValueError(f"cells_per_support {cells_per_support!r} is not valid: expected "
                         f"1 to {MAX_CELLS_PER_SUPPORT}")
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    dim = len(lo)
    length = hi - lo
    edge = (support + skin) / cells_per_support
    least = 2 * cells_per_support + 1
    shape = np.zeros(dim, np.int64)
    cell = np.zeros(dim)
    periodic = np.zeros(dim, np.int8)
    for axis in range(dim):
        if axis in periodic_axes:
            count = int(math.floor(length[axis] / edge + 1e-12))
            if count < least:
                raise ValueError(
                    f"domain length {float(length[axis])!r} on periodic axis {axis} is not "
                    f"valid: expected at least {least} cells of {float(edge)!r} m "
                    f"(support {float(support)!r} m and skin {float(skin)!r} m over "
                    f"cells_per_support {cells_per_support})"
                )
            periodic[axis] = 1
            shape[axis] = count
            cell[axis] = length[axis] / count
        else:
            shape[axis] = max(1, int(math.ceil(length[axis] / edge)))
            cell[axis] = edge
    return Grid(lo, cell, shape, periodic, length, float(support), int(cells_per_support))




def rebuilds_early(last: float, before: float, skin: float) -> bool:
    """Whether a table with a skin is rebuilt at once, unmeasured: the largest displacements
    measured at the last two table calls since the build, `last` and `before` [m] (0 where
    there was none), carried on one call at the same rate, pass half the skin. Both
    backends apply it before `keeps_table`, so they rebuild on the same calls, and the GPU
    can keep the table on trust and check it after the pass is queued (gpu/backend.py): a
    check that fails costs that pass again, which the trend makes rare."""
    return last + (last - before) > 0.5 * skin


def keeps_table(largest_displacement: float, skin: float) -> bool:
    """Whether a table built with a skin of `skin` [m] still lists every neighbour pair once
    no particle has moved more than `largest_displacement` [m] since it was built: while
    each has moved at most s/2, a pair closer than 2h now was closer than 2h + s then.
    False without a skin (the table is rebuilt every step) and for a NaN."""
    return skin > 0.0 and largest_displacement <= 0.5 * skin


def n_cells(grid: Grid) -> int:
    return int(np.prod(grid.shape))
