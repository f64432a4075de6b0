"""find_surface: which fluid particles lie on the free surface (a stage for pictures only).

Method: Marrone, Colagrossi, Le Touze & Graziani (2010), "Fast free-surface
detection and level-set function definition in SPH solvers", J. Comput. Phys. 229,
3652-3663. Two steps per fluid particle a, over its neighbours b of every kind (fluid,
wall, body) inside the support 2h, found through the cell table:

1. The renormalisation matrix (Randles & Libersky 1996)
       B_a = sum_b V_b (x_b - x_a) (x) grad_a W_ab = sum_b V_b (-dW/dr / r) x_ab (x) x_ab
   is the identity in a full neighbourhood; its smallest eigenvalue lambda drops where the
   support is cut. lambda <= 0.2: surface (a drop, a thin sheet); lambda > 0.75: interior;
   in between, step 2 decides (Marrone's thresholds). The comparisons lambda > c are made by
   Sylvester's criterion (every leading minor of B - c I positive), not by an eigen-solve,
   so both backends do the same arithmetic.
2. The normal n = nu / |nu|, nu = -B^-1 sum_b V_b grad_a W_ab (the renormalised gradient of
   the kernel sum, pointing out of the fluid; B^-1 = adj(B) / det B and det B > 0 here, so
   the adjugate gives the direction), and the scan region ("umbrella") about n: b lies in
   it if |x_ab| < sqrt(2) h and the angle between x_b - x_a and n is below pi/4, or
   |x_ab| >= sqrt(2) h and |x_b - x_T| < h, with x_T = x_a + h n. a is surface iff no
   neighbour lies in it. This is Marrone's 3D region; it is used in 2D too (their 2D
   region differs only in where its far half is cut: a square about x_T instead of the
   circle).

Choices: every particle counts with the lattice volume V = dx^d (not m/rho), so the test
is geometric, the same on both backends, and a snapshot (positions, kinds) holds all it
needs. Walls and bodies count as neighbours, so fluid against a wall or body is not
surface; where the free surface meets a wall, the wall above the water level covers the
last fluid particle next to it, so the red line of a picture ends there.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..grid import make_grid, n_cells
from ..particles import FLUID, LOST
from .arrays import Table
from .kernels import KERNEL_IDS, gradient_factor, kernel_norm
from .periodic import pair_vector
from .table import build_table, neighbour_cells, new_scratch

LAMBDA_SURFACE = 0.2  # lambda <= this: surface without the scan (Marrone et al. 2010)
LAMBDA_INTERIOR = 0.75  # lambda > this: interior without the scan
SQRT2 = 1.4142135623730951


@njit(cache=True, inline="always")
def eigenvalues_above(b, dim, c):
    """True iff every eigenvalue of the symmetric (dim, dim) matrix b exceeds c
    (Sylvester: the leading minors of b - c I are all positive)."""
    m00 = b[0, 0] - c
    if not m00 > 0.0:
        return False
    m11 = b[1, 1] - c
    minor2 = m00 * m11 - b[0, 1] * b[0, 1]
    if not minor2 > 0.0:
        return False
    if dim == 2:
        return True
    m22 = b[2, 2] - c
    det = (m00 * (m11 * m22 - b[1, 2] * b[1, 2])
           - b[0, 1] * (b[0, 1] * m22 - b[1, 2] * b[0, 2])
           + b[0, 2] * (b[0, 1] * b[1, 2] - m11 * b[0, 2]))
    return det > 0.0


@njit(cache=True, inline="always")
def adjugate_times(b, dim, g, out):
    """out = adj(b) g for a symmetric (dim, dim) matrix b (adj(b) = det(b) b^-1)."""
    if dim == 2:
        out[0] = b[1, 1] * g[0] - b[0, 1] * g[1]
        out[1] = b[0, 0] * g[1] - b[0, 1] * g[0]
        return
    c00 = b[1, 1] * b[2, 2] - b[1, 2] * b[1, 2]
    c01 = b[0, 2] * b[1, 2] - b[0, 1] * b[2, 2]
    c02 = b[0, 1] * b[1, 2] - b[0, 2] * b[1, 1]
    c11 = b[0, 0] * b[2, 2] - b[0, 2] * b[0, 2]
    c12 = b[0, 1] * b[0, 2] - b[0, 0] * b[1, 2]
    c22 = b[0, 0] * b[1, 1] - b[0, 1] * b[0, 1]
    out[0] = c00 * g[0] + c01 * g[1] + c02 * g[2]
    out[1] = c01 * g[0] + c11 * g[1] + c12 * g[2]
    out[2] = c02 * g[0] + c12 * g[1] + c22 * g[2]


class SurfaceKernel(NamedTuple):
    """The kernel the surface test weighs neighbours with, and the particles' volume."""

    kernel_id: int
    h: float  # [m]
    alpha_d: float  # [1/m^d]
    volume: float  # dx^d, every particle's [m^d]


@njit(cache=True)
def renormalisation_sums(a, x, table, kernel, b_matrix, gradient, scratch):
    """Step 1 for particle a: B_a = sum_b V (-dW/dr / r) x_ab (x) x_ab into b_matrix and
    sum_b V grad_a W_ab into gradient, over its neighbours of every kind."""
    dim = x.shape[1]
    grid, head, next_in_cell = table.grid, table.head, table.next_in_cell
    rab, cells = scratch.rab, scratch.cells
    support2 = grid.support * grid.support
    inv_h = 1.0 / kernel.h
    grad_norm = kernel.alpha_d / (kernel.h * kernel.h)  # as Physics.grad_norm
    for k in range(dim):
        gradient[k] = 0.0
        for m in range(dim):
            b_matrix[k, m] = 0.0
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if b != a:
                r2 = pair_vector(x, a, b, grid.periodic, grid.box_length, rab)
                if r2 < support2 and r2 > 0.0:
                    f = gradient_factor(kernel.kernel_id, np.sqrt(r2), inv_h, grad_norm)
                    for k in range(dim):
                        gradient[k] += f * rab[k]  # grad_a W_ab = dW/dr x_ab / r
                        for m in range(dim):
                            b_matrix[k, m] -= f * rab[k] * rab[m]
            b = next_in_cell[b]
    for k in range(dim):
        gradient[k] *= kernel.volume
        for m in range(dim):
            b_matrix[k, m] *= kernel.volume


@njit(cache=True)
def umbrella_is_covered(a, x, table, nu, h, scratch):
    """Step 2 for particle a: whether a neighbour lies in the scan region about the unit
    normal nu (within sqrt(2) h at less than pi/4 from nu, or within h of x_a + h nu)."""
    dim = x.shape[1]
    grid, head, next_in_cell = table.grid, table.head, table.next_in_cell
    rab, cells = scratch.rab, scratch.cells
    support2 = grid.support * grid.support
    near2 = 2.0 * h * h  # (sqrt(2) h)^2
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if b != a:
                r2 = pair_vector(x, a, b, grid.periodic, grid.box_length, rab)  # x_a - x_b
                if r2 < support2 and r2 > 0.0:
                    if r2 < near2:
                        # angle(x_b - x_a, n) < pi/4: sqrt(2) n . x_ba > |x_ba|
                        along = 0.0
                        for k in range(dim):
                            along -= nu[k] * rab[k]
                        if SQRT2 * along > np.sqrt(r2):
                            return True
                    else:
                        # |x_b - x_T| < h, x_b - x_T = x_ba - h n
                        d2 = 0.0
                        for k in range(dim):
                            d = -rab[k] - h * nu[k]
                            d2 += d * d
                        if d2 < h * h:
                            return True
            b = next_in_cell[b]
    return False


@njit(cache=True)
def is_surface(a, x, table, kernel, b_matrix, gradient, nu, scratch):
    """Whether fluid particle a is on the free surface (Marrone et al. 2010, the module)."""
    dim = x.shape[1]
    renormalisation_sums(a, x, table, kernel, b_matrix, gradient, scratch)
    if not eigenvalues_above(b_matrix, dim, LAMBDA_SURFACE):
        return True
    if eigenvalues_above(b_matrix, dim, LAMBDA_INTERIOR):
        return False
    # step 2: n = nu / |nu|, nu = -adj(B) sum_b V_b grad_a W_ab; scan the umbrella
    adjugate_times(b_matrix, dim, gradient, nu)
    norm2 = 0.0
    for k in range(dim):
        nu[k] = -nu[k]
        norm2 += nu[k] * nu[k]
    if not norm2 > 0.0:
        return False  # no open direction
    norm = np.sqrt(norm2)
    for k in range(dim):
        nu[k] /= norm
    return not umbrella_is_covered(a, x, table, nu, kernel.h, scratch)


@njit(cache=True)
def find_surface(x, kind, table, kernel, surface):
    """Free-surface flags of the fluid particles (Marrone et al. 2010, see the module).

    Inputs: x (N, d) positions [m]; kind (N,); table (reference/arrays.py Table) of these
    positions; kernel (SurfaceKernel). Output: surface (N,) int8, 1 on free-surface fluid
    particles, 0 elsewhere (walls, bodies, lost particles and fluid outside the grid
    included).
    """
    dim = x.shape[1]
    scratch = new_scratch(dim)
    b_matrix = np.empty((dim, dim))
    gradient = np.empty(dim)
    nu = np.empty(dim)
    for a in range(x.shape[0]):
        surface[a] = 0
        if kind[a] == FLUID and table.cell_of[a] >= 0:
            if is_surface(a, x, table, kernel, b_matrix, gradient, nu, scratch):
                surface[a] = 1


def particle_volume(params) -> float:
    """dx^d [m^d]: the volume every particle counts with in `find_surface`."""
    return float(params.dx) ** int(params.dim)


def surface_of_backend(backend) -> np.ndarray:
    """Surface flags (N,) int8, scene order, of a reference backend's current state, through
    its own table (the last build_table was of the current positions: each step ends with
    an evaluation at the positions it ends with)."""
    params = backend.params
    pt = backend.particles
    surface = np.zeros(pt.n, np.int8)
    kernel = SurfaceKernel(backend.phys.kernel_id, backend.phys.h, backend.phys.alpha_d,
                           particle_volume(params))
    find_surface(pt.x, pt.kind, backend.table(), kernel, surface)
    return surface


def surface_of_positions(x, kind, dx: float, h: float, kernel: str, domain,
                         periodic=()) -> np.ndarray:
    """Surface flags (N,) int8 of particles at x (N, d) [m] of kinds `kind` (N,), with their
    own cell table over `domain` = (lo, hi) [m]: for snapshots written without flags.
    dx [m] the particle spacing, h [m] the smoothing length, kernel 'wendland' or 'cubic',
    periodic the periodic axes."""
    x = np.array(x, dtype=np.float64, order="C")  # a copy: periodic axes are wrapped in it
    kind = np.ascontiguousarray(kind, dtype=np.int8)
    if x.ndim != 2 or x.shape[1] not in (2, 3) or kind.shape != (x.shape[0],):
        raise ValueError(f"x of shape {x.shape} and kind of shape {kind.shape} are not valid: "
                         "expected (N, 2) or (N, 3) and (N,)")
    if kernel not in KERNEL_IDS:
        raise ValueError(f"kernel={kernel!r} is not valid: expected one of {list(KERNEL_IDS)}")
    if not (dx > 0 and h > 0):
        raise ValueError(f"dx={dx!r}, h={h!r} are not valid: expected both > 0 [m]")
    dim = x.shape[1]
    lo, hi = (np.asarray(b, dtype=np.float64) for b in domain)
    grid = make_grid(lo, hi, 2.0 * h, tuple(periodic))
    if grid.periodic.any():
        from .periodic import wrap_into_box

        wrap_into_box(x, grid.periodic, grid.lo, grid.box_length)
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell = np.full(len(x), -1, np.int64)
    cell_of = np.full(len(x), -1, np.int64)
    build_table(x, kind, grid, head, next_in_cell, cell_of)
    kernel_id = KERNEL_IDS[kernel]
    surface = np.zeros(len(x), np.int8)
    kernel = SurfaceKernel(kernel_id, float(h), kernel_norm(kernel_id, dim, float(h)),
                           float(dx) ** dim)
    find_surface(x, kind, Table(grid, head, next_in_cell, cell_of), kernel, surface)
    surface[kind == LOST] = 0
    return surface
