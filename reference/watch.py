"""The per-step watch: the first particle that shows a fault, in index order."""

import math

from numba import njit

from ..faults import DENSITY_OUT_OF_BAND, LEFT_DOMAIN, NO_FAULT, NOT_FINITE
from ..particles import FLUID, LOST


@njit(cache=True, inline="always")
def fault_of(i, x, v, rho, kind, cell_of, rho0, band):
    """Particle i's fault, checked in this order: non-finite state, density out of band, an
    active particle outside the grid (cell_of < 0); NO_FAULT if none (or if it is lost)."""
    if kind[i] == LOST:
        return NO_FAULT
    for k in range(x.shape[1]):
        if not (math.isfinite(x[i, k]) and math.isfinite(v[i, k])):
            return NOT_FINITE
    if kind[i] == FLUID:
        if not math.isfinite(rho[i]):
            return NOT_FINITE
        if abs(rho[i] / rho0 - 1.0) > band:
            return DENSITY_OUT_OF_BAND
    if cell_of[i] < 0:
        return LEFT_DOMAIN
    return NO_FAULT


@njit(cache=True)
def first_fault(x, v, rho, kind, cell_of, rho0, band, rank):
    """(code, slot) of the faulty particle of lowest rank (its original index; rank (N,) is
    the identity unless the particles were reordered), or (NO_FAULT, -1) if none."""
    code, first = NO_FAULT, -1
    for i in range(x.shape[0]):
        if first >= 0 and rank[i] > rank[first]:
            continue
        found = fault_of(i, x, v, rho, kind, cell_of, rho0, band)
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
