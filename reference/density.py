"""compute_density_pressure: density (summation or continuity rate) and the Tait pressure.

Only fluid particles carry SPH density; walls and bodies act through the repulsive force.
"""

import numpy as np
from numba import njit, prange

from ..particles import FLUID, WALL
from .kernels import gradient_factor, kernel_w
from .pair_loop import pair_loop
from .periodic import pair_vector
from .table import MAX_NEIGHBOUR_CELLS, neighbour_cells
from .vectors import difference_dot


@njit(cache=True, inline="always")
def tait_pressure(rho, phys):
    """p = B [(rho/rho0)^gamma - 1] + p_background (Monaghan 1994; FORMULAS.md 2)."""
    return phys.B * ((rho / phys.rho0) ** phys.gamma - 1.0) + phys.p_background


@njit(cache=True, inline="always")
def add_continuity_pair(rate, vdotr, f, m_b, volume_b, diffused_a, diffused_b, rab, phys):
    """`rate` plus the continuity pair term of fluid particle a and fluid neighbour b
    (vdotr = v_ab . r_ab, f = (dW/dr)/r so that grad_a W_ab = f r_ab; volume_b = V_b =
    m_b/rho_b):
        m_b v_ab . grad_a W_ab
        + delta h c0 V_b 2 (rho_a - rho_b) r_ab . grad W / r^2   (Molteni & Colagrossi 2009)
    with the density difference less its hydrostatic part rho0 [(1 + rho0 g.r_ab / B)^(1/gamma)
    - 1] for delta_method 'fourtakas' (Fourtakas et al. 2019). The difference is taken of
    diffused_a, diffused_b: rho_a, rho_b, or with delta_lagged the previous step's densities
    (a damping term in the three-level step v^{n+1} = v^{n-1} + 2 dt F^n grows the odd-even
    mode when evaluated at level n and damps it at level n-1, as in DuFort-Frankel). The
    terms are added one after the other, as the GPU's continuity.cuh adds them (which takes
    rho_b and divides in the pair: docs, step 4). Used by `density_rates` and, for the
    one-pass integrator, by reference/force.py (V_b from its `volume`)."""
    rate += m_b * vdotr * f
    if phys.use_delta:
        difference = diffused_a - diffused_b
        if phys.hydrostatic_delta:
            g_dot_r = 0.0
            for k in range(rab.shape[0]):
                g_dot_r += phys.gravity[k] * rab[k]
            difference -= phys.rho0 * (
                (1.0 + phys.rho0 * g_dot_r / phys.B) ** (1.0 / phys.gamma) - 1.0)
        rate += phys.delta * phys.h * phys.c0 * volume_b * 2.0 * difference * f
    return rate


@njit(cache=True)
def tait_pressures(rho, kind, cell_of, phys, p):
    """p = tait_pressure(rho) of every fluid particle in the table, and with phys.dbc of
    every wall particle (the one-pass integrator's first step of compute_rates). prange:
    serial as compiled here, on every core in reference/parallel.py."""
    for a in prange(rho.shape[0]):
        if (kind[a] == FLUID or (phys.dbc and kind[a] == WALL)) and cell_of[a] >= 0:
            p[a] = tait_pressure(rho[a], phys)


@pair_loop
def density_rates(x, v, rho, m, kind, grid, head, next_in_cell, cell_of, phys, drho, rho_new,
                  n_fluid_neighbours, shift, first, last, cells, rab, gradient_c):
    """The sums over neighbours of fluid particles first..last-1: the continuity rate into
    drho or the summation into rho_new, the fluid neighbour counts, the shift. Each writes
    only its own entries of the outputs. Scratch: cells (MAX_NEIGHBOUR_CELLS,) int64, rab and
    gradient_c (d,)."""
    dim = x.shape[1]
    support2 = phys.support * phys.support
    periodic = grid.periodic
    box_length = grid.box_length
    for a in range(first, last):
        if kind[a] != FLUID or cell_of[a] < 0:
            continue
        # Summation: rho_a = sum_b m_b W_ab, self included (Monaghan 1992).
        rho_sum = m[a] * kernel_w(phys.kernel_id, 0.0, phys.alpha_d)
        rate = 0.0
        count = 0
        for k in range(dim):
            gradient_c[k] = 0.0
        n_near = neighbour_cells(cell_of[a], grid, cells)
        for c in range(n_near):
            b = head[cells[c]]
            while b >= 0:
                if b != a and kind[b] == FLUID:
                    r2 = pair_vector(x, a, b, periodic, box_length, rab)
                    if r2 < support2:
                        r = np.sqrt(r2)
                        q = r / phys.h
                        count += 1
                        if phys.use_shifting:
                            # sum_b V_b [1 + R (W_ab/W(dx))^n] grad W_ab, R = 0.2, n = 4
                            ratio = kernel_w(phys.kernel_id, q, phys.alpha_d) / phys.w_dx
                            weight = (m[b] / rho[b]) * (1.0 + 0.2 * ratio**4) * (
                                gradient_factor(phys.kernel_id, r, phys.inv_h, phys.grad_norm)
                            )
                            for k in range(dim):
                                gradient_c[k] += weight * rab[k]
                        if phys.summation:
                            rho_sum += m[b] * kernel_w(phys.kernel_id, q, phys.alpha_d)
                        else:
                            # grad_a W_ab = f r_ab
                            f = gradient_factor(phys.kernel_id, r, phys.inv_h, phys.grad_norm)
                            vdotr = difference_dot(v, a, b, rab)
                            rate = add_continuity_pair(rate, vdotr, f, m[b], m[b] / rho[b],
                                                       rho[a], rho[b], rab, phys)
                elif b != a and kind[b] == WALL and phys.dbc:
                    # a dynamic boundary particle: in the continuity sum as a particle at
                    # rest (no diffusion with it, not a fluid neighbour)
                    rate += wall_continuity_term(x, v, m, a, b, periodic, box_length, rab,
                                                 support2, phys)
                b = next_in_cell[b]
        n_fluid_neighbours[a] = count
        if phys.use_shifting:
            for k in range(dim):
                shift[a, k] = -phys.shift_coefficient * gradient_c[k]
        if phys.summation:
            rho_new[a] = rho_sum
        else:
            drho[a] = rate


@pair_loop
def wall_continuity_term(x, v, m, a, b, periodic, box_length, rab, support2, phys):
    """m_b v_ab . grad_a W_ab of a pair with one dynamic boundary particle (0 beyond the
    support): the continuity equation's term alone, as DualSPHysics sums it for DBC."""
    r2 = pair_vector(x, a, b, periodic, box_length, rab)
    if r2 >= support2:
        return 0.0
    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h, phys.grad_norm)
    return m[b] * difference_dot(v, a, b, rab) * f


@pair_loop
def wall_density_rates(x, v, m, kind, grid, head, next_in_cell, cell_of, phys, drho, first,
                       last, cells, rab):
    """The continuity rate of the dynamic boundary particles among first..last-1 (Crespo et
    al. 2007): drho_a/dt = sum over fluid b of m_b v_ab . grad_a W_ab. A wall's density
    rises as fluid presses towards it, and its Tait pressure pushes the fluid back. Scratch:
    cells (MAX_NEIGHBOUR_CELLS,) int64, rab (d,)."""
    support2 = phys.support * phys.support
    for a in range(first, last):
        if kind[a] != WALL or cell_of[a] < 0:
            continue
        rate = 0.0
        n_near = neighbour_cells(cell_of[a], grid, cells)
        for c in range(n_near):
            b = head[cells[c]]
            while b >= 0:
                if kind[b] == FLUID:
                    rate += wall_continuity_term(x, v, m, a, b, grid.periodic,
                                                 grid.box_length, rab, support2, phys)
                b = next_in_cell[b]
        drho[a] = rate


@njit(cache=True)
def compute_density_pressure(
    x, v, rho, m, kind, grid, head, next_in_cell, cell_of, phys, density_step, drho, p,
    n_fluid_neighbours, shift, blocks,
):
    """Density and pressure of every fluid particle (and, with phys.dbc, of every dynamic
    boundary particle: its continuity rate from the fluid around it, its density, kept at
    rho0 or above, and its Tait pressure).

    Inputs: x, v (N, d); rho, m (N,); kind (N,); the table (grid, head, next_in_cell,
    cell_of); phys; density_step [s], the part of the step the new continuity rate still
    has to carry the density (dt/2 after velocity Verlet's drift, 0 otherwise), applied
    before the pressure so that the force sees p(rho) at the positions' time level;
    blocks (B + 1,), the particle loop cut into B blocks of indices blocks[j]..blocks[j+1]
    ([0, N] here: one block).
    Outputs: drho (N,) the continuity rate [kg/m^3/s] (continuity), or rho overwritten by
    the summation (summation); p (N,) [Pa]; n_fluid_neighbours (N,) fluid neighbours inside
    the support, self excluded; shift (N, d) the particle shift of Sun et al. (2017) [m]
    (only with phys.use_shifting).

    Compiled as here, prange is range and the stage is serial. Each particle's sums touch
    only its own outputs, so reference/parallel.py compiles this same function with
    parallel=True, where prange hands the blocks (and the particles of the pressure loop)
    to threads, with the same result to the bit.
    """
    n, dim = x.shape
    rho_new = np.empty(n) if phys.summation else rho
    for block in prange(blocks.shape[0] - 1):
        cells = np.empty(MAX_NEIGHBOUR_CELLS, np.int64)  # each block's own scratch
        rab = np.empty(dim)
        gradient_c = np.empty(dim)
        density_rates(x, v, rho, m, kind, grid, head, next_in_cell, cell_of, phys, drho,
                      rho_new, n_fluid_neighbours, shift, blocks[block], blocks[block + 1],
                      cells, rab, gradient_c)
        if phys.dbc:
            wall_density_rates(x, v, m, kind, grid, head, next_in_cell, cell_of, phys, drho,
                               blocks[block], blocks[block + 1], cells, rab)
    for a in prange(n):
        if phys.dbc and kind[a] == WALL and cell_of[a] >= 0:
            # no lower than rho0: a wall that pulled on the fluid would suck it in
            # (DualSPHysics bounds its boundary densities the same way)
            if density_step != 0.0:
                rho[a] = max(rho[a] + density_step * drho[a], phys.rho0)
            p[a] = tait_pressure(rho[a], phys)
        if kind[a] == FLUID and cell_of[a] >= 0:
            if phys.summation:
                rho[a] = rho_new[a]
            elif density_step != 0.0:
                rho[a] += density_step * drho[a]
            p[a] = tait_pressure(rho[a], phys)
