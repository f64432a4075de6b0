"""compute_force: the acceleration of every fluid particle and the reactions on body particles.

Fluid particle a, over its neighbours b, the sum of the pair terms below, each its own
function, in this order (docs/theory.md sections 4, 6 and 11):
    viscous_speed          mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2), its largest |mu_ab|
                           kept for the time step
    artificial_viscosity   Pi_ab = -alpha c0 mu_ab / rho_ab where v_ab . r_ab < 0
                           (Monaghan 1992)
    momentum               - m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab
                           (Monaghan 1992)
    laminar_viscosity      m_b 4 nu (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2))
                           v_ab (Morris et al. 1997, Lo & Shao 2002)
    boundary_repulsion     m_k/(m_a + m_k) Gamma(y) chi(x) n_k from a wall or body particle
                           k (Monaghan 2005, reference/boundary.py)
and gravity. b runs over the fluid neighbours and, with walls that carry pressure (boundary
'dbc', Crespo et al. 2007; 'adami', Adami et al. 2012), the wall particles, pressure
neighbours at rest with their own density and pressure. With wall_slip 'no-slip' (boundary
'adami'), the viscous terms of a pair with a wall or body particle b (artificial_viscosity,
laminar_viscosity) take v_ab = v_a - v_visc_b, its no-slip velocity (Adami et al. 2012,
eqs. 22-23; reference/density.py `no_slip_velocity`); continuity, the pressure term and
the time step's viscous_speed keep its own velocity (`viscous_velocities`). With
the one-pass integrator ('verlet-dualsphysics') the same walk also sums the density rate's
terms (reference/density.py `continuity` and `density_diffusion`).

Body particle k, over its neighbours:
    body_reaction          minus the repulsion k exerts on fluid particle b, m_b/m_k of it
                           (Newton's third law, the poster's line), into acc
    body_contact           the same law between k and a wall or another body's particle,
                           both ways, into contact_acc
or, where bodies carry pressure (boundary 'adami'), the fluid's terms above with k and b
swapped (viscous_speed, artificial_viscosity, momentum, laminar_viscosity) into acc, and
    contact_spring         a spring-dashpot with a wall or another body's particle closer
                           than dx (Cundall & Strack 1979), into contact_acc
"""

import numpy as np
from numba import njit

from ..particles import BODY, FLUID, WALL
from .arrays import ForceRates, PairState, SurfaceFrames, Table
from .boundary import boundary_strength
from .density import continuity, density_diffusion, wall_density_rate
from .kernels import gradient_factor
from .periodic import pair_vector
from .table import neighbour_cells, new_scratch
from .vectors import add_scaled, difference_dot, difference_dot_of

# ------------------------------------------------------------------ the pair terms


@njit(cache=True, inline="always")
def viscous_speed(vdotr, r2, phys):
    """mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2) [m/s], eta^2 = 0.01 h^2 (Monaghan 1992)."""
    return phys.h * vdotr / (r2 + phys.eta2)


@njit(cache=True, inline="always")
def artificial_viscosity(vdotr, mu, rho_a, rho_b, phys):
    """Pi_ab = -alpha c0 mu_ab / rho_ab, rho_ab = (rho_a + rho_b)/2, where the pair
    approaches (v_ab . r_ab < 0), else 0 (Monaghan 1992)."""
    if vdotr < 0.0:
        return -phys.alpha * phys.c0 * mu / (0.5 * (rho_a + rho_b))
    return 0.0


@njit(cache=True, inline="always")
def momentum(acc, a, m_b, pa_rho2, pb_rho2, pi_ab, f, rab):
    """acc_a += - m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab, grad_a W_ab = f r_ab:
    the symmetric pressure gradient, which conserves momentum pair by pair (Monaghan 1992)."""
    add_scaled(acc, a, -m_b * (pa_rho2 + pb_rho2 + pi_ab) * f, rab)


@njit(cache=True, inline="always")
def laminar_viscosity(acc, v_a, a, v_b, b, m_b, rho_a, rho_b, f, r2, phys):
    """acc_a += m_b 4 nu (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2)) v_ab
    (Morris et al. 1997, Lo & Shao 2002), with r_ab . grad_a W_ab = f r_ab^2 and
    v_ab = v_a[a] - v_b[b] (the state's velocities, or a wall's no-slip one in v_b)."""
    lam = m_b * 4.0 * phys.nu * f * r2 / ((rho_a + rho_b) * (r2 + phys.eta2))
    for k in range(acc.shape[1]):
        acc[a, k] += lam * (v_a[a, k] - v_b[b, k])


@njit(cache=True, inline="always")
def viscous_velocities(state, kind_a, kind_b, phys):
    """The arrays the viscous terms read the velocities of a and b from: the state's
    velocities, but with phys.no_slip the no-slip velocity v_visc of a wall or body particle
    paired with a fluid one (Adami, Hu & Adams 2012, eq. 23, in the viscous terms only;
    PySPH's SolidWallNoSlipBC). The artificial viscosity takes it too, as the viscosity a
    scene without nu has (Adami et al. use only a physical one; PySPH's schemes pass the
    wall's own velocity to their artificial viscosity, DualSPHysics's mDBC no-slip the
    extrapolated one to both). The time step's viscous speed keeps the pair's own
    velocities: it bounds how fast the particles themselves close (Monaghan & Kos 1999)."""
    if phys.no_slip and kind_a != FLUID:
        return state.v_visc, state.v
    if phys.no_slip and kind_b != FLUID:
        return state.v, state.v_visc
    return state.v, state.v


@njit(cache=True, inline="always")
def boundary_repulsion(acc, a, b, m, rab, frames, phys):
    """acc_a += m_b/(m_a + m_b) Gamma(y) chi(x) n_b, the Monaghan (2005) force of wall or
    body particle b on particle a at r_ab from it (reference/boundary.py)."""
    strength = boundary_strength(rab, b, frames, phys.h, phys.beta_wall)
    if strength != 0.0:
        scale = m[b] / (m[a] + m[b]) * strength
        for k in range(rab.shape[0]):
            acc[a, k] += scale * frames.normal[b, k]


@njit(cache=True, inline="always")
def body_reaction(acc, a, b, m, rba, frames, phys):
    """acc_a -= m_b/(m_b + m_a) Gamma chi n_a: body particle a takes minus the force its
    surface exerts on fluid particle b at r_ba from it, per unit of its own mass (Newton's
    third law: m_a acc_a = - m_b f_b)."""
    strength = boundary_strength(rba, a, frames, phys.h, phys.beta_wall)
    if strength != 0.0:
        scale = m[b] / (m[b] + m[a]) * strength
        for k in range(rba.shape[0]):
            acc[a, k] -= scale * frames.normal[a, k]


@njit(cache=True, inline="always")
def body_contact(contact_acc, a, b, m, rab, rba, other_body, frames, phys):
    """contact_acc_a += m_b/(m_a + m_b) [Gamma chi(r_ab) n_b - Gamma chi(r_ba) n_a]: the
    Monaghan (2005) law between body particle a and a wall particle b (the first term) or
    another body's particle b (both terms, each surface pushing the other)."""
    push = boundary_strength(rab, b, frames, phys.h, phys.beta_wall)
    scale = m[b] / (m[a] + m[b])
    for k in range(rab.shape[0]):
        contact_acc[a, k] += scale * push * frames.normal[b, k]
    if other_body:
        back = boundary_strength(rba, a, frames, phys.h, phys.beta_wall)
        for k in range(rab.shape[0]):
            contact_acc[a, k] -= scale * back * frames.normal[a, k]


@njit(cache=True, inline="always")
def contact_spring(contact_acc, a, b, v, r2, rab, phys):
    """contact_acc_a += [k (d - r) - c v_ab . e] e, e = r_ab / r, where r_ab < d: a linear
    spring-dashpot (Cundall & Strack 1979) between body particle a and a wall particle or
    another body's particle b, per unit mass. d = 2 dx: a body resting on the floor keeps a
    layer of fluid under it (twinsph/parameters.py CONTACT_REST_SPACINGS); k = (c0/h)^2,
    whose period the time step resolves at any CFL number up to 1; c = 2 zeta sqrt(k)
    (CONTACT_DAMPING_RATIO)."""
    r = np.sqrt(r2)
    if r >= phys.contact_distance or r == 0.0:
        return
    approach = difference_dot(v, a, b, rab) / r  # v_ab . e, < 0 while closing
    push = phys.contact_stiffness * (phys.contact_distance - r) - phys.contact_damping * approach
    for k in range(rab.shape[0]):
        contact_acc[a, k] += push * rab[k] / r


# ------------------------------------------------------------------ the walks


@njit(cache=True)
def fluid_force_sums(a, state, frames, table, phys, rates, scratch):
    """The sums over the neighbours of fluid particle a into its rows of `rates` (cleared
    by the caller): acceleration, largest |mu_ab|, and with phys.one_pass the continuity
    rate and the fluid neighbour count; then gravity."""
    x, v, rho, p, m, kind = state.x, state.v, state.rho, state.p, state.m, state.kind
    diffused = state.rho_previous if phys.delta_lagged else rho  # what delta-SPH diffuses
    grid = table.grid
    rab = scratch.rab
    acc, visc_max = rates.acc, rates.visc_max
    support2 = phys.support * phys.support
    pa_rho2 = p[a] / (rho[a] * rho[a])
    rate = 0.0
    count = 0
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    periodic, box_length = grid.periodic, grid.box_length
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if b != a:
                r2 = pair_vector(x, a, b, periodic, box_length, rab)
                kb = kind[b]
                if r2 >= support2:
                    pass
                elif (kb == FLUID or (kb == WALL and phys.pressure_walls)
                      or (kb == BODY and phys.pressure_bodies)):
                    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h,
                                        phys.grad_norm)
                    vdotr = difference_dot(v, a, b, rab)
                    if phys.one_pass:
                        rate = continuity(rate, vdotr, f, m[b])
                        if kb == FLUID:
                            count += 1
                            if phys.use_delta:
                                rate = density_diffusion(rate, f, m[b] / rho[b], diffused[a],
                                                         diffused[b], rab, phys)
                    mu = viscous_speed(vdotr, r2, phys)
                    if abs(mu) > visc_max[a]:
                        visc_max[a] = abs(mu)
                    v_a, v_b = viscous_velocities(state, FLUID, kb, phys)
                    pi_ab = 0.0
                    if phys.use_artificial_viscosity:
                        if phys.no_slip and kb != FLUID:  # v_ab with b's no-slip velocity
                            vdotr = difference_dot_of(v_a, a, v_b, b, rab)
                            mu = viscous_speed(vdotr, r2, phys)
                        pi_ab = artificial_viscosity(vdotr, mu, rho[a], rho[b], phys)
                    momentum(acc, a, m[b], pa_rho2, p[b] / (rho[b] * rho[b]), pi_ab, f, rab)
                    if phys.use_laminar_viscosity:
                        laminar_viscosity(acc, v_a, a, v_b, b, m[b], rho[a], rho[b], f, r2,
                                          phys)
                elif (kb == WALL and phys.use_walls) or (kb == BODY and phys.use_bodies):
                    boundary_repulsion(acc, a, b, m, rab, frames, phys)
            b = next_in_cell[b]
    if phys.use_gravity:
        for k in range(x.shape[1]):
            acc[a, k] += phys.gravity[k]
    if phys.one_pass:
        rates.drho[a] = rate
        rates.n_fluid_neighbours[a] = count


@njit(cache=True)
def body_pressure_sums(a, state, table, phys, rates, scratch):
    """The sums over the neighbours of body particle a that carries pressure (boundary
    'adami') into its rows of `rates`: the fluid's pressure and viscous forces on it into
    acc, the same pair terms as the fluid's walk with a and b swapped (so that m_a acc_a is
    minus the force on the fluid, pair by pair, with phys.no_slip too), the extrapolated
    pressure of wall particles and other bodies' particles into acc (the pressure term
    alone), and the contact springs with them into contact_acc."""
    x, v, rho, p, m, kind, body_id = (state.x, state.v, state.rho, state.p, state.m,
                                      state.kind, state.body_id)
    grid = table.grid
    rab = scratch.rab
    acc = rates.acc
    support2 = phys.support * phys.support
    pa_rho2 = p[a] / (rho[a] * rho[a])
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if b != a:
                r2 = pair_vector(x, a, b, grid.periodic, grid.box_length, rab)
                kb = kind[b]
                if r2 >= support2:
                    pass
                elif kb == FLUID:
                    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h,
                                        phys.grad_norm)
                    # the fluid's viscous terms with a's no-slip velocity (no_slip), so
                    # that each pair's force is minus the fluid's
                    v_a, v_b = viscous_velocities(state, BODY, FLUID, phys)
                    pi_ab = 0.0
                    if phys.use_artificial_viscosity:
                        vdotr = difference_dot_of(v_a, a, v_b, b, rab)
                        pi_ab = artificial_viscosity(vdotr, viscous_speed(vdotr, r2, phys),
                                                     rho[a], rho[b], phys)
                    momentum(acc, a, m[b], pa_rho2, p[b] / (rho[b] * rho[b]), pi_ab, f, rab)
                    if phys.use_laminar_viscosity:
                        laminar_viscosity(acc, v_a, a, v_b, b, m[b], rho[a], rho[b], f, r2,
                                          phys)
                elif kb == WALL or (kb == BODY and body_id[b] != body_id[a]):
                    # the wall's (or other body's) particles stand in for the fluid beyond
                    # them, as they do for the fluid: their extrapolated pressure on a, so
                    # that a thin layer of fluid between the two surfaces carries its whole
                    # pressure; p_background where no fluid is near
                    f = gradient_factor(phys.kernel_id, np.sqrt(r2), phys.inv_h,
                                        phys.grad_norm)
                    momentum(acc, a, m[b], pa_rho2, p[b] / (rho[b] * rho[b]), 0.0, f, rab)
                    contact_spring(rates.contact_acc, a, b, v, r2, rab, phys)
            b = next_in_cell[b]


@njit(cache=True)
def body_force_sums(a, state, frames, table, phys, rates, scratch):
    """The sums over the neighbours of body particle a into its rows of `rates` (cleared
    by the caller): the fluid's reaction into acc, the contact with walls and other bodies
    into contact_acc."""
    x, m, kind, body_id = state.x, state.m, state.kind, state.body_id
    grid = table.grid
    rab, rba = scratch.rab, scratch.rba
    support2 = phys.support * phys.support
    head, next_in_cell, cells = table.head, table.next_in_cell, scratch.cells
    periodic, box_length = grid.periodic, grid.box_length
    n_near = neighbour_cells(table.cell_of[a], grid, cells)
    for c in range(n_near):
        b = head[cells[c]]
        while b >= 0:
            if b != a and pair_vector(x, a, b, periodic, box_length, rab) < support2:
                kb = kind[b]
                if kb == FLUID:
                    pair_vector(x, b, a, periodic, box_length, rba)
                    body_reaction(rates.acc, a, b, m, rba, frames, phys)
                elif (kb == WALL and phys.use_walls) or (kb == BODY and body_id[b] != body_id[a]):
                    if kb == BODY:
                        pair_vector(x, b, a, periodic, box_length, rba)
                    body_contact(rates.contact_acc, a, b, m, rab, rba, kb == BODY, frames,
                                 phys)
            b = next_in_cell[b]


@njit(cache=True)
def force_of(a, state, frames, table, phys, rates, scratch):
    """Particle a's rows of `rates`: cleared, then its sums (`fluid_force_sums`,
    `body_force_sums`); with phys.one_pass and phys.dbc a wall particle's continuity rate
    (reference/density.py `wall_density_rate`), which the density stage sums otherwise."""
    kind = state.kind
    for k in range(state.x.shape[1]):
        rates.acc[a, k] = 0.0
        rates.contact_acc[a, k] = 0.0
    rates.visc_max[a] = 0.0
    if table.cell_of[a] < 0:
        return
    if kind[a] == FLUID:
        fluid_force_sums(a, state, frames, table, phys, rates, scratch)
    elif kind[a] == BODY and phys.pressure_bodies:
        body_pressure_sums(a, state, table, phys, rates, scratch)
    elif kind[a] == BODY and phys.use_bodies:
        body_force_sums(a, state, frames, table, phys, rates, scratch)
    elif kind[a] == WALL and phys.one_pass and phys.dbc:
        rates.drho[a] = wall_density_rate(a, state, table, phys, scratch)


# ------------------------------------------------------------------ the stage


@njit(cache=True)
def compute_force(state: PairState, frames: SurfaceFrames, table: Table, phys,
                  rates: ForceRates):
    """Accelerations from the state, one particle after another (`force_of`).

    state, frames, table, rates: reference/arrays.py; phys: reference/physics.py. Writes
    every row of rates.acc [m/s^2] (fluid: total; body: the fluid's reaction),
    rates.contact_acc (bodies: walls and other bodies), rates.visc_max [m/s] for the time
    step; with phys.one_pass also rates.drho, the continuity rate of every fluid particle
    (and with phys.dbc of every wall particle), and rates.n_fluid_neighbours.
    """
    scratch = new_scratch(state.x.shape[1])
    for a in range(state.x.shape[0]):
        force_of(a, state, frames, table, phys, rates, scratch)
