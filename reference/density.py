"""compute_density_pressure: density (summation or continuity rate) and the Tait pressure.

Fluid particle a, over its fluid neighbours b, the sum of the pair terms below, each its own
function, in this order (docs/theory.md sections 2 and 5):
    shifting_gradient   V_b [1 + 0.2 (W_ab/W(dx))^4] grad_a W_ab       (Sun et al. 2017)
    summation           rho_a = sum_b m_b W_ab, self included            (Monaghan 1992)
 or continuity          drho_a/dt = sum_b m_b v_ab . grad_a W_ab        (Monaghan 1992)
    density_diffusion   + delta h c0 V_b 2 (rho_a - rho_b) r_ab . grad_a W_ab / r_ab^2
                        (Molteni & Colagrossi 2009; less its hydrostatic part, Fourtakas et
                        al. 2019)
then tait_pressure. Walls and bodies act through the force, except walls that carry
pressure, which are continuity neighbours of the fluid at rest: dynamic boundary particles
(boundary 'dbc', Crespo et al. 2007), whose own density follows the continuity equation of
the fluid around them (`wall_density_rate`), or the generalised wall of Adami, Hu & Adams
(2012) (boundary 'adami'), whose pressure is extrapolated from the fluid around them each
time the fluid's is computed (`wall_pressure`); with wall_slip 'no-slip', the same walk
also gives them the velocity the fluid's viscous terms see (`no_slip_velocity`).
"""

import numpy as np
from numba import njit

from ..particles import BODY, FLUID, WALL
from .arrays import DensityRates, PairState, Table
from .kernels import gradient_factor, kernel_w
from .periodic import pair_vector
from .table import neighbour_cells, new_scratch
from .vectors import difference_dot

# ------------------------------------------------------------------ the pair terms


@njit(cache=True, inline="always")
def summation(rho_sum, m_b, q, phys):
    """rho_sum + m_b W_ab, W at q = r_ab / h (Monaghan 1992)."""
    return rho_sum + m_b * kernel_w(phys.kernel_id, q, phys.alpha_d)


@njit(cache=True, inline="always")
def continuity(rate, vdotr, f, m_b):
    """rate + m_b v_ab . grad_a W_ab, with vdotr = v_ab . r_ab and f = (dW/dr)/r, so that
    grad_a W_ab = f r_ab (Monaghan 1992). Also the whole term of a pair with a dynamic
    boundary particle (Crespo et al. 2007: no diffusion with it)."""
    return rate + m_b * vdotr * f


@njit(cache=True, inline="always")
def density_diffusion(rate, f, volume_b, diffused_a, diffused_b, rab, phys):
    """rate + delta h c0 V_b 2 (rho_a - rho_b) f, the delta-SPH term of Molteni & Colagrossi
    (2009), with V_b = m_b / rho_b and f r_ab^2 = r_ab . grad_a W_ab.

    The difference is taken of diffused_a, diffused_b: rho_a, rho_b, or with delta_lagged
    the previous step's densities (a damping term in the three-level step v^{n+1} = v^{n-1}
    + 2 dt F^n grows the odd-even mode when evaluated at level n and damps it at level n-1,
    as in DuFort-Frankel: docs, step 6). With delta_method 'fourtakas' the difference is
    less its hydrostatic part rho0 [(1 + rho0 g . r_ab / B)^(1/gamma) - 1] (Fourtakas et al.
    2019)."""
    difference = diffused_a - diffused_b
    if phys.hydrostatic_delta:
        g_dot_r = 0.0
        for k in range(rab.shape[0]):
            g_dot_r += phys.gravity[k] * rab[k]
        difference -= phys.rho0 * (
            (1.0 + phys.rho0 * g_dot_r / phys.B) ** (1.0 / phys.gamma) - 1.0)
    return rate + phys.delta * phys.h * phys.c0 * volume_b * 2.0 * difference * f


@njit(cache=True, inline="always")
def shifting_gradient(gradient, m_b, rho_b, r, q, rab, phys):
    """gradient += V_b [1 + R (W_ab/W(dx))^n] grad_a W_ab, R = 0.2, n = 4: the concentration
    gradient of the particle shift of Sun et al. (2017)."""
    ratio = kernel_w(phys.kernel_id, q, phys.alpha_d) / phys.w_dx
    weight = (m_b / rho_b) * (1.0 + 0.2 * ratio**4) * (
        gradient_factor(phys.kernel_id, r, phys.inv_h, phys.grad_norm)
    )
    for k in range(rab.shape[0]):
        gradient[k] += weight * rab[k]


@njit(cache=True, inline="always")
def tait_pressure(rho, phys):
    """p = B [(rho/rho0)^gamma - 1] + p_background (Monaghan 1994; docs/theory.md section 2)."""
    return phys.B * ((rho / phys.rho0) ** phys.gamma - 1.0) + phys.p_background


# ------------------------------------------------------------------ the walks


@njit(cache=True)
def density_sums(a, state, table, phys, rates, scratch):
    """The sums over the neighbours of fluid particle a into its rows of `rates`: the
    continuity rate (drho) or the summed density (rho_new), the fluid neighbour count, the
    shift. Reads the fluid neighbours and, with phys.dbc, the wall particles."""
    x, v, rho, m, kind = state.x, state.v, state.rho, state.m, state.kind
    grid = table.grid
    rab, gradient = scratch.rab, scratch.gradient
    support2 = phys.support * phys.support
    rho_sum = m[a] * kernel_w(phys.kernel_id, 0.0, phys.alpha_d)  # the self term
    rate = 0.0
    count = 0
    for k in range(x.shape[1]):
        gradient[k] = 0.0
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    periodic, box_length = grid.periodic, grid.box_length
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            fluid_b = kind[b] == FLUID
            if b != a and (fluid_b or (kind[b] == WALL and phys.pressure_walls)
                           or (kind[b] == BODY and phys.pressure_bodies)):
                r2 = pair_vector(x, a, b, periodic, box_length, rab)
                if r2 < support2 and not fluid_b:
                    # a wall or body that carries pressure: in the continuity sum with its
                    # own velocity, with no diffusion (not a fluid neighbour)
                    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h,
                                        phys.grad_norm)
                    rate = continuity(rate, difference_dot(v, a, b, rab), f, m[b])
                elif r2 < support2:
                    r = np.sqrt(r2)
                    q = r / phys.h
                    count += 1
                    if phys.use_shifting:
                        shifting_gradient(gradient, m[b], rho[b], r, q, rab, phys)
                    if phys.summation:
                        rho_sum = summation(rho_sum, m[b], q, phys)
                    else:
                        f = gradient_factor(phys.kernel_id, r, phys.inv_h, phys.grad_norm)
                        rate = continuity(rate, difference_dot(v, a, b, rab), f, m[b])
                        if phys.use_delta:
                            rate = density_diffusion(rate, f, m[b] / rho[b], rho[a], rho[b],
                                                     rab, phys)
            b = next_in_cell[b]
    rates.n_fluid_neighbours[a] = count
    if phys.use_shifting:
        for k in range(x.shape[1]):
            rates.shift[a, k] = -phys.shift_coefficient * gradient[k]
    if phys.summation:
        rates.rho_new[a] = rho_sum
    else:
        rates.drho[a] = rate


@njit(cache=True)
def wall_density_rate(a, state, table, phys, scratch):
    """The continuity rate of dynamic boundary particle a (Crespo et al. 2007):
    drho_a/dt = sum over fluid b of m_b v_ab . grad_a W_ab. A wall's density rises as fluid
    presses towards it, and its Tait pressure pushes the fluid back."""
    x, v, m, kind = state.x, state.v, state.m, state.kind
    grid = table.grid
    rab = scratch.rab
    support2 = phys.support * phys.support
    rate = 0.0
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    periodic, box_length = grid.periodic, grid.box_length
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if kind[b] == FLUID:
                r2 = pair_vector(x, a, b, periodic, box_length, rab)
                if r2 < support2:
                    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h,
                                        phys.grad_norm)
                    rate = continuity(rate, difference_dot(v, a, b, rab), f, m[b])
            b = next_in_cell[b]
    return rate


@njit(cache=True, inline="always")
def no_slip_velocity(v_visc, v, a, velocity_sum, weights):
    """v_visc_a = 2 v_a - v~_a, v~_a = sum_f v_f W_af / sum_f W_af (0 where no fluid is
    near): the velocity wall or body particle a shows the fluid's viscous terms, the fluid's
    Shepard-smoothed velocity around it mirrored about its own (Adami, Hu & Adams 2012,
    eqs. 22-23; PySPH's SetWallVelocity), so that the viscous stress sees a velocity that
    reaches v_a at the wall's face (no-slip). v_a: 0 for a wall, a body's rigid velocity."""
    for k in range(v.shape[1]):
        smoothed = velocity_sum[k] / weights if weights > 0.0 else 0.0
        v_visc[a, k] = 2.0 * v[a, k] - smoothed


@njit(cache=True)
def wall_pressure(a, state, table, phys, scratch):
    """Wall or body particle a's pressure and density from the fluid around it (Adami, Hu &
    Adams 2012, eq. 27): p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f r_wf W_wf] /
    sum_f W_wf, r_wf = r_w - r_f, with a_w = 0 for a wall (they stand still) and a body's
    acceleration for its particles (the linear part: the spin's share, of order omega^2 r
    and alpha r, is left out); no lower than p_background (a wall that pulled on the fluid
    would suck it in, as DualSPHysics bounds its boundary densities at rho0), and
    p_background where no fluid is near. The density is the Tait equation's inverse,
    rho_w = rho0 [(p_w - p_background)/B + 1]^(1/gamma). With phys.no_slip, also its
    `no_slip_velocity` from the same weights."""
    x, rho, p, kind = state.x, state.rho, state.p, state.kind
    v, velocity_sum = state.v, scratch.velocity_sum
    moving = kind[a] == BODY
    body = state.body_id[a]
    grid = table.grid
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    rab = scratch.rab
    support2 = phys.support * phys.support
    weights = 0.0
    pressure_sum = 0.0
    head_sum = 0.0  # g . sum_f rho_f r_wf W_wf
    for k in range(x.shape[1]):
        velocity_sum[k] = 0.0  # sum_f v_f W_wf (no_slip)
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if kind[b] == FLUID:
                r2 = pair_vector(x, a, b, grid.periodic, grid.box_length, rab)
                if r2 < support2:
                    w = kernel_w(phys.kernel_id, np.sqrt(r2) * phys.inv_h, phys.alpha_d)
                    weights += w
                    pressure_sum += p[b] * w
                    g_dot_r = 0.0  # (g - a_w) . r_wf
                    for k in range(x.shape[1]):
                        g_k = phys.gravity[k]
                        if moving:
                            g_k -= state.body_acc[body, k]
                        g_dot_r += g_k * rab[k]
                    head_sum += rho[b] * g_dot_r * w
                    if phys.no_slip:
                        for k in range(x.shape[1]):
                            velocity_sum[k] += v[b, k] * w
            b = next_in_cell[b]
    p_w = phys.p_background
    if weights > 0.0:
        p_w = max((pressure_sum + head_sum) / weights, phys.p_background)
    p[a] = p_w
    rho[a] = phys.rho0 * ((p_w - phys.p_background) / phys.B + 1.0) ** (1.0 / phys.gamma)
    if phys.no_slip:
        no_slip_velocity(state.v_visc, v, a, velocity_sum, weights)


@njit(cache=True)
def wall_pressure_of(a, state, table, phys, scratch):
    """`wall_pressure` of particle a if it is a wall particle in the table (boundary
    'adami'), or a body particle where bodies carry pressure."""
    kind = state.kind[a]
    if table.cell_of[a] >= 0 and ((kind == WALL and phys.adami)
                                  or (kind == BODY and phys.pressure_bodies)):
        wall_pressure(a, state, table, phys, scratch)


@njit(cache=True)
def density_of(a, state, table, phys, rates, scratch):
    """Particle a's sums (`density_sums` for a fluid particle, `wall_density_rate` for a
    dynamic boundary particle; nothing for the others)."""
    if table.cell_of[a] < 0:
        return
    if state.kind[a] == FLUID:
        density_sums(a, state, table, phys, rates, scratch)
    elif state.kind[a] == WALL and phys.dbc:
        rates.drho[a] = wall_density_rate(a, state, table, phys, scratch)


@njit(cache=True)
def update_density_pressure(a, state, table, phys, density_step, rates):
    """Particle a's density from its sums (the summed density, or rho += density_step drho
    for the continuity rate) and its Tait pressure; a dynamic boundary particle's density is
    kept at rho0 or above (a wall that pulled on the fluid would suck it in; DualSPHysics
    bounds its boundary densities the same way)."""
    rho, kind = state.rho, state.kind
    if table.cell_of[a] < 0:
        return
    if kind[a] == WALL and phys.dbc:
        if density_step != 0.0:
            rho[a] = max(rho[a] + density_step * rates.drho[a], phys.rho0)
        state.p[a] = tait_pressure(rho[a], phys)
    elif kind[a] == FLUID:
        if phys.summation:
            rho[a] = rates.rho_new[a]
        elif density_step != 0.0:
            rho[a] += density_step * rates.drho[a]
        state.p[a] = tait_pressure(rho[a], phys)


@njit(cache=True)
def tait_pressure_of(a, state, table, phys):
    """p = tait_pressure(rho) of particle a if it is a fluid particle in the table, or with
    phys.dbc a wall particle (the one-pass integrator's first step of compute_rates)."""
    kind = state.kind
    if (kind[a] == FLUID or (phys.dbc and kind[a] == WALL)) and table.cell_of[a] >= 0:
        state.p[a] = tait_pressure(state.rho[a], phys)


# ------------------------------------------------------------------ the stages


@njit(cache=True)
def compute_density_pressure(state: PairState, table: Table, phys, density_step,
                             rates: DensityRates):
    """Density and pressure of every fluid particle (and, with phys.dbc, of every dynamic
    boundary particle; with phys.adami, then every wall particle's from the fluid's).

    state, table: reference/arrays.py; phys: reference/physics.py; density_step [s], the
    part of the step the new continuity rate still has to carry the density (dt/2 after
    velocity Verlet's drift, 0 otherwise), applied before the pressure so that the force
    sees p(rho) at the positions' time level. Writes `rates` (drho [kg/m^3/s] or rho_new,
    n_fluid_neighbours, shift [m]), then rho and p [Pa] of `state`. Separate loops: every
    sum reads the neighbours' densities as they were before any is updated, and a wall's
    pressure the fluid's after.
    """
    scratch = new_scratch(state.x.shape[1])
    for a in range(state.x.shape[0]):
        density_of(a, state, table, phys, rates, scratch)
    for a in range(state.x.shape[0]):
        update_density_pressure(a, state, table, phys, density_step, rates)
    if phys.adami or phys.pressure_bodies:  # from the fluid's new pressures
        for a in range(state.x.shape[0]):
            wall_pressure_of(a, state, table, phys, scratch)


@njit(cache=True)
def tait_pressures(state: PairState, table: Table, phys):
    """`tait_pressure_of` every particle, then with phys.adami `wall_pressure_of` every
    particle."""
    for a in range(state.x.shape[0]):
        tait_pressure_of(a, state, table, phys)
    if phys.adami or phys.pressure_bodies:
        scratch = new_scratch(state.x.shape[1])
        for a in range(state.x.shape[0]):
            wall_pressure_of(a, state, table, phys, scratch)
