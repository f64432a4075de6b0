"""The arrays the neighbour walks read and write, grouped by what they hold.

A walk over the neighbours of one particle reads the particles' state, the cell table and,
for the Monaghan (2005) boundary, the surface frames of wall and body particles; it writes
its particle's rows of the rates. Grouped as NamedTuples (which Numba passes as one
argument each, by value: the arrays inside are the same arrays), every stage and walk
takes a handful of arguments whose names say what they hold.
"""

from typing import NamedTuple

import numpy as np

from ..grid import Grid


class PairState(NamedTuple):
    """What the walks read of every particle (N rows each, SI units)."""

    x: np.ndarray  # (N, d) positions [m]
    v: np.ndarray  # (N, d) velocities [m/s]
    rho: np.ndarray  # (N,) densities [kg/m^3]
    p: np.ndarray  # (N,) pressures [Pa]
    m: np.ndarray  # (N,) masses [kg]
    kind: np.ndarray  # (N,) int8 FLUID, WALL, BODY or LOST (twinsph/particles.py)
    body_id: np.ndarray  # (N,) the body of each body particle
    rho_previous: np.ndarray  # (N,) rho^{n-1}, which delta_lagged diffuses
    body_acc: np.ndarray  # (nb, d) each body's acceleration [m/s^2], 0 while fixed: the
    # extrapolated pressure of its particles reads it (boundary 'adami')
    v_visc: np.ndarray  # (N, d) the velocity the viscous terms see of each wall and body
    # particle, 2 v_w - v~_w [m/s] (wall_slip 'no-slip', written by the wall-pressure stage;
    # else (1, d), unread)


class SurfaceFrames(NamedTuple):
    """The surface frame of each wall and body particle (the Monaghan 2005 boundary)."""

    normal: np.ndarray  # (N, d) outward unit normal
    tangent1: np.ndarray  # (N, d) first lattice direction along the surface
    tangent2: np.ndarray  # (N, d) second lattice direction (3D)
    spacing: np.ndarray  # (N, 2) boundary particle spacing along tangent1, tangent2 [m]
    curved: np.ndarray  # (N,) int8, 1 where the surface is curved (one radial hat)


class Table(NamedTuple):
    """The cell table (reference/table.py): the grid and its linked lists."""

    grid: Grid
    head: np.ndarray  # (n_cells,) first particle of each cell, -1 if empty
    next_in_cell: np.ndarray  # (N,) the particle after each in its cell, -1 at the end
    cell_of: np.ndarray  # (N,) the cell each particle is listed under, -1 outside or lost


class ForceRates(NamedTuple):
    """What compute_force writes, a row per particle."""

    acc: np.ndarray  # (N, d) [m/s^2] fluid: total; body: the reaction of the fluid
    contact_acc: np.ndarray  # (N, d) [m/s^2] body: walls and other bodies
    visc_max: np.ndarray  # (N,) max_b |h v_ab . r_ab / (r_ab^2 + eta^2)| [m/s]
    drho: np.ndarray  # (N,) the continuity rate [kg/m^3/s] (one pass only)
    n_fluid_neighbours: np.ndarray  # (N,) fluid neighbours inside the support (one pass)


class DensityRates(NamedTuple):
    """What the density walk writes, a row per particle."""

    drho: np.ndarray  # (N,) the continuity rate [kg/m^3/s] (continuity)
    rho_new: np.ndarray  # (N,) the summed density [kg/m^3] (summation)
    n_fluid_neighbours: np.ndarray  # (N,) fluid neighbours inside the support, self excluded
    shift: np.ndarray  # (N, d) the particle shift [m] (shifting; else (1, d))


class Scratch(NamedTuple):
    """A walk's own working arrays (one set per thread where walks run side by side)."""

    cells: np.ndarray  # (MAX_NEIGHBOUR_CELLS,) int64 the stencil's cell hashes
    rab: np.ndarray  # (d,) r_a - r_b
    rba: np.ndarray  # (d,) r_b - r_a
    gradient: np.ndarray  # (d,) a vector sum over the neighbours (shifting)
    velocity_sum: np.ndarray  # (d,) sum_f v_f W_wf (wall_slip 'no-slip')
