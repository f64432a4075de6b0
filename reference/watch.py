"""The per-step watch: the first particle that shows a fault, in index order."""

import math

from numba import njit

from ..faults import DENSITY_OUT_OF_BAND, LEFT_DOMAIN, NO_FAULT, NOT_FINITE
from ..particles import FLUID, LOST


@njit(cache=True)
def first_fault(x, v, rho, kind, cell_of, rho0, band, rank):
    """(code, slot) of the faulty particle of lowest rank (its original index; rank (N,) is
    the identity unless the particles were reordered), or (NO_FAULT, -1) if none.
    A particle's fault is the first of: non-finite state, density out of band, an active
    particle outside the grid (cell_of < 0)."""
    dim = x.shape[1]
    code, first = NO_FAULT, -1
    for i in range(x.shape[0]):
        if kind[i] == LOST or (first >= 0 and rank[i] > rank[first]):
            continue
        found = NO_FAULT
        for k in range(dim):
            if not (math.isfinite(x[i, k]) and math.isfinite(v[i, k])):
                found = NOT_FINITE
        if found == NO_FAULT and kind[i] == FLUID:
            if not math.isfinite(rho[i]):
                found = NOT_FINITE
            elif abs(rho[i] / rho0 - 1.0) > band:
                found = DENSITY_OUT_OF_BAND
        if found == NO_FAULT and cell_of[i] < 0:
            found = LEFT_DOMAIN
        if found != NO_FAULT:
            code, first = found, i
    return code, first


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
