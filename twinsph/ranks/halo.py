"""The halo: copies of the neighbouring slabs' particles that a rank's pair sums read.

A particle a of rank r is listed under a cell of r's slab; the serial table walks, for a,
the (2n + 1)^d cells around it, n = Grid.reach, so every neighbour of a is listed within n
columns of r's slab. The halo of r is therefore every particle listed in those columns
(`Slabs.near`): with a table skin s the cells are (2h + s)/n wide, so the halo holds every
particle within the support plus the skin of the cut at the build. It is chosen at every
table rebuild (`rows_to`), and between rebuilds its rows are refreshed, before every pair
pass that reads them, by sending the same rows again (`refresh`): positions, velocities,
densities, pressures and the previous step's density (and the surface frames of bodies),
in the same order.
"""

from __future__ import annotations

import numpy as np

from .decomposition import Slabs
from .transport import send_rows

#: What a refresh sends: the fields of a neighbour b that the pair sums read and the
#: integrator changes (reference/arrays.py PairState; m and kind stay, and so do the surface
#: frames but for a body's)
REFRESHED = ("x", "v", "rho", "p", "rho_start")
#: ... and, in a scene with bodies, the surface frames, which turn with a body.
TURNING = ("normal", "tangent1", "tangent2")


def rows_to(slabs: Slabs, column: np.ndarray, listed: np.ndarray, reach: int,
            me: int) -> list[np.ndarray]:
    """For every rank s, the rows of this rank's own particles that s holds as halo: those
    listed in the table (`listed` (N,) bool) in a column (N,) within `reach` columns of s's
    slab; none for this rank itself."""
    return [np.empty(0, np.int64) if s == me
            else np.flatnonzero(listed & slabs.near(column, s, reach))
            for s in range(slabs.ranks)]


def refresh(comm, fields: dict[str, np.ndarray], n_owned: int, sent: list[np.ndarray],
            received_counts: np.ndarray) -> None:
    """Write the owners' current values over the halo rows n_owned.. of each of `fields`
    (name: (N, ...) array: REFRESHED, and TURNING where there are bodies), sending
    this rank's rows `sent` to each rank as at the build."""
    names = tuple(fields)
    incoming = send_rows(comm, [fields[name] for name in names], sent, received_counts)
    for name, values in zip(names, incoming, strict=True):
        fields[name][n_owned:] = values
