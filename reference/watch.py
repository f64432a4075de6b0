"""The per-step watch: the first particle that shows a fault, in index order."""

import math

from numba import njit

from ..faults import DENSITY_OUT_OF_BAND, LEFT_DOMAIN, NO_FAULT, NOT_FINITE
from ..particles import FLUID, LOST


@njit(cache=True)
def first_fault(x, v, rho, kind, cell_of, rho0, band):
    """(code, particle) of the first fault: non-finite state, density out of band, or an
    active particle outside the grid (cell_of < 0); (NO_FAULT, -1) if none."""
    dim = x.shape[1]
    for i in range(x.shape[0]):
        if kind[i] == LOST:
            continue
        for k in range(dim):
            if not (math.isfinite(x[i, k]) and math.isfinite(v[i, k])):
                return NOT_FINITE, i
        if kind[i] == FLUID:
            if not math.isfinite(rho[i]):
                return NOT_FINITE, i
            if abs(rho[i] / rho0 - 1.0) > band:
                return DENSITY_OUT_OF_BAND, i
        if cell_of[i] < 0:
            return LEFT_DOMAIN, i
    return NO_FAULT, -1


@njit(cache=True)
def drop_outside(x, v, kind, cell_of):
    """Mark active particles outside the grid as LOST (on_leave='drop'); returns how many."""
    dropped = 0
    for i in range(x.shape[0]):
        if kind[i] == FLUID and cell_of[i] < 0:
            kind[i] = LOST
            for k in range(x.shape[1]):
                v[i, k] = 0.0
            dropped += 1
    return dropped
