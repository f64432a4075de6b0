// force.cu: compute_force (reference/force.py), one thread per particle, the same pair
// terms under the same names in the same order (docs/theory.md sections 4, 6 and 11):
//   viscous_speed         mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2), its largest |mu_ab| kept
//   artificial_viscosity  Pi_ab = -alpha c0 mu_ab / rho_ab on approach (Monaghan 1992)
//   momentum              - m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab
//   laminar_viscosity     m_b 4 nu (r_ab . grad W) / ((rho_a + rho_b)(r^2 + eta^2)) v_ab
//                         (Morris et al. 1997, Lo & Shao 2002)
//   boundary_repulsion    m_k/(m_a + m_k) Gamma chi n_k of wall and body particles
//                         (Monaghan 2005)
// and gravity, over the fluid neighbours of fluid particle a (`fluid_force_sums`); a body
// particle takes body_reaction and body_contact (`body_force_sums`). The surface frames
// (normal, tangents, spacing, curved) are rows of the frame table, one per wall or body
// particle, found through frame_row (sph.cuh, gpu/layout.py FRAME).
// Defines: USE_WALLS, USE_BODIES, USE_ARTIFICIAL_VISCOSITY, USE_LAMINAR_VISCOSITY,
// USE_GRAVITY; a scene without walls or bodies carries no boundary code at all.
// ONE_PASS (integrator 'verlet-dualsphysics'): the same walk also sums the continuity rate
// of each fluid particle and counts its fluid neighbours (continuity.cuh `continuity` and
// `density_diffusion`, with USE_DELTA and DELTA_HYDROSTATIC as in density.cu), which
// compute_density_rate does otherwise. DELTA_LAGGED (scene delta_lagged): the diffusion from
// rho^{n-1} (rho_previous).
// PRESSURE_WALLS (boundary 'dbc' or 'adami'): wall particles are pressure neighbours of the
// fluid, with their own density and pressure, and USE_WALLS is off (no Monaghan force, no
// frame table); with USE_DBC and ONE_PASS a wall particle's continuity rate is summed here
// too. PRESSURE_BODIES (boundary 'adami' with bodies): body particles too, and a body
// particle takes the fluid's pair terms with the roles swapped, the pressure term with wall
// particles and other bodies' particles, and contact_spring (`body_pressure_sums`) instead of
// body_reaction and body_contact.
// NO_SLIP (wall_slip 'no-slip'): the viscous terms (artificial_viscosity, laminar_viscosity)
// of a fluid particle's pairs with walls and bodies, both ways, take v_ab with the wall or
// body particle's no-slip velocity v_visc (Adami et al. 2012, eq. 23; density.cu
// wall_pressure writes it); continuity, momentum's pressure and visc_max keep its own.
#include "sph.cuh"
#if ONE_PASS
#include "continuity.cuh"
#endif

// ------------------------------------------------------------------ the pair terms

// mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2) [m/s], eta^2 = 0.01 h^2 (Monaghan 1992)
__device__ __forceinline__ REAL viscous_speed(REAL vdotr, REAL r2, const Physics& P) {
    return P.h * vdotr / (r2 + P.eta2);
}

// Pi_ab = -alpha c0 mu_ab / rho_ab, rho_ab = (rho_a + rho_b)/2, where the pair approaches
// (v_ab . r_ab < 0), else 0 (Monaghan 1992)
__device__ __forceinline__ REAL artificial_viscosity(REAL vdotr, REAL mu, REAL rho_a,
                                                     REAL rho_b, const Physics& P) {
    if (vdotr < R(0.0)) return -P.alpha * P.c0 * mu / (R(0.5) * (rho_a + rho_b));
    return R(0.0);
}

// acc_a += - m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab, grad_a W_ab = f r_ab: the
// symmetric pressure gradient (Monaghan 1992)
__device__ __forceinline__ void momentum(REAL acc_a[DIM], REAL m_b, REAL pa_rho2, REAL pb_rho2,
                                         REAL pi_ab, REAL f, const REAL rab[DIM]) {
    REAL scale = -m_b * (pa_rho2 + pb_rho2 + pi_ab) * f;
#pragma unroll
    for (int k = 0; k < DIM; ++k) acc_a[k] += scale * rab[k];
}

// acc_a += m_b 4 nu (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2)) v_ab (Morris
// et al. 1997, Lo & Shao 2002), r_ab . grad_a W_ab = f r_ab^2; vab = v_a - v_b
__device__ __forceinline__ void laminar_viscosity(REAL acc_a[DIM], const REAL vab[DIM],
                                                  REAL m_b, REAL rho_a, REAL rho_b, REAL f,
                                                  REAL r2, const Physics& P) {
    REAL lam = m_b * R(4.0) * P.nu * f * r2 / ((rho_a + rho_b) * (r2 + P.eta2));
#pragma unroll
    for (int k = 0; k < DIM; ++k) acc_a[k] += lam * vab[k];
}

// acc_a += m_b/(m_a + m_b) Gamma(y) chi(x) n_b, the Monaghan (2005) force of wall or body
// particle b (frame row frame_b) on particle a at r_ab from it
__device__ __forceinline__ void boundary_repulsion(REAL acc_a[DIM], REAL m_a, REAL m_b,
                                                   const REAL rab[DIM], int frame_b,
                                                   const SurfaceFrames& F, const Physics& P) {
    REAL strength = boundary_strength(rab, frame_b, F, P.h, P.beta_wall);
    if (strength != R(0.0)) {
        REAL scale = m_b / (m_a + m_b) * strength;
#pragma unroll
        for (int k = 0; k < DIM; ++k) acc_a[k] += scale * F.normal[frame_b * DIM + k];
    }
}

// acc_a -= m_b/(m_b + m_a) Gamma chi n_a: body particle a (frame row frame_a) takes minus the
// force its surface exerts on fluid particle b at r_ba from it (Newton's third law)
__device__ __forceinline__ void body_reaction(REAL acc_a[DIM], REAL m_a, REAL m_b,
                                              const REAL rba[DIM], int frame_a,
                                              const SurfaceFrames& F, const Physics& P) {
    REAL strength = boundary_strength(rba, frame_a, F, P.h, P.beta_wall);
    if (strength != R(0.0)) {
        REAL scale = m_b / (m_b + m_a) * strength;
#pragma unroll
        for (int k = 0; k < DIM; ++k) acc_a[k] -= scale * F.normal[frame_a * DIM + k];
    }
}

// contact_a += m_b/(m_a + m_b) [Gamma chi(r_ab) n_b - Gamma chi(r_ba) n_a]: the Monaghan
// (2005) law between body particle a and a wall particle b (the first term) or another
// body's particle b (both terms, other_body)
__device__ __forceinline__ void body_contact(REAL contact_a[DIM], REAL m_a, REAL m_b,
                                             const REAL rab[DIM], const REAL rba[DIM],
                                             bool other_body, int frame_a, int frame_b,
                                             const SurfaceFrames& F, const Physics& P) {
    REAL push = boundary_strength(rab, frame_b, F, P.h, P.beta_wall);
    REAL scale = m_b / (m_a + m_b);
#pragma unroll
    for (int k = 0; k < DIM; ++k) contact_a[k] += scale * push * F.normal[frame_b * DIM + k];
    if (other_body) {
        REAL back = boundary_strength(rba, frame_a, F, P.h, P.beta_wall);
#pragma unroll
        for (int k = 0; k < DIM; ++k) contact_a[k] -= scale * back * F.normal[frame_a * DIM + k];
    }
}

#if PRESSURE_BODIES
// contact_a += [k (d - r) - c v_ab . e] e, e = r_ab / r, where r_ab < d: the linear
// spring-dashpot (Cundall & Strack 1979) between body particle a and a wall particle or
// another body's particle b, per unit mass (reference/force.py contact_spring)
__device__ __forceinline__ void contact_spring(REAL contact_a[DIM], const REAL vab[DIM],
                                               REAL r2, const REAL rab[DIM],
                                               const Physics& P) {
    const REAL r = sqrt(r2);
    if (r >= P.contact_distance || r == R(0.0)) return;
    REAL vdotr = R(0.0);
#pragma unroll
    for (int k = 0; k < DIM; ++k) vdotr += vab[k] * rab[k];
    const REAL approach = vdotr / r;  // v_ab . e, < 0 while closing
    const REAL push = P.contact_stiffness * (P.contact_distance - r)
                      - P.contact_damping * approach;
#pragma unroll
    for (int k = 0; k < DIM; ++k) contact_a[k] += push * rab[k] / r;
}
#endif

// ------------------------------------------------------------------ the walks

// The sums over the neighbours of fluid particle a (in cell cell_a) into acc_a, visc_a and,
// with ONE_PASS, rate and count; then gravity (reference/force.py fluid_force_sums).
__device__ __forceinline__ void fluid_force_sums(
    int a, int cell_a, const REAL* __restrict__ x, const REAL* __restrict__ v,
    const REAL* __restrict__ rho, const REAL* __restrict__ p, const REAL* __restrict__ m,
    const signed char* __restrict__ kind, const REAL* __restrict__ rho_previous,
    const int* __restrict__ frame_id, const int* __restrict__ original_id, int first_boundary,
    const SurfaceFrames& F, const int* __restrict__ cell_start,
    const int* __restrict__ cell_end, const REAL* __restrict__ v_visc, const Physics& P,
    const Grid& G, REAL acc_a[DIM], REAL& visc_a, REAL& rate, int& count)
{
    const REAL rho_a = rho[a];
    const REAL m_a = particle_mass(m, a, FLUID, P);
    const REAL pa_rho2 = p[a] / (rho_a * rho_a);
    REAL va[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) va[k] = v[a * DIM + k];
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        const REAL r2 = pair_vector(x, a, b, P, rab);
        const int kind_b = kind[b];
        const REAL m_b = particle_mass(m, b, kind_b, P);
        // a wall or body particle that carries pressure is a pressure neighbour like a
        // fluid one, with its own velocity, density and pressure (Crespo et al. 2007; Adami
        // et al. 2012)
        const bool pressure_pair = kind_b == FLUID || (PRESSURE_WALLS && kind_b == WALL)
                                   || (PRESSURE_BODIES && kind_b == BODY);
        if (pressure_pair) {
            const REAL f = gradient_factor(sqrt(r2), P.inv_h, P.grad_norm);
            REAL vab[DIM];
            REAL vdotr = R(0.0);
#pragma unroll
            for (int k = 0; k < DIM; ++k) {
                vab[k] = va[k] - v[b * DIM + k];
                vdotr += vab[k] * rab[k];
            }
#if ONE_PASS
            rate = continuity(rate, vdotr, f, m_b);
            if (kind_b == FLUID) {
                ++count;
#if USE_DELTA && DELTA_LAGGED
                rate = density_diffusion(rate, f, m_b / rho[b], rho_previous[a],
                                         rho_previous[b], rab, P);
#elif USE_DELTA
                rate = density_diffusion(rate, f, m_b / rho[b], rho_a, rho[b], rab, P);
#endif
            }
#endif
            REAL mu = viscous_speed(vdotr, r2, P);
            if (fabs(mu) > visc_a) visc_a = fabs(mu);
#if NO_SLIP
            if (kind_b != FLUID) {
                // the viscous terms see b's no-slip velocity (reference/force.py
                // viscous_velocities); the time step's mu above keeps its own
                vdotr = R(0.0);
#pragma unroll
                for (int k = 0; k < DIM; ++k) {
                    vab[k] = va[k] - v_visc[b * DIM + k];
                    vdotr += vab[k] * rab[k];
                }
                mu = viscous_speed(vdotr, r2, P);
            }
#endif
            REAL pi_ab = R(0.0);
#if USE_ARTIFICIAL_VISCOSITY
            pi_ab = artificial_viscosity(vdotr, mu, rho_a, rho[b], P);
#endif
            momentum(acc_a, m_b, pa_rho2, p[b] / (rho[b] * rho[b]), pi_ab, f, rab);
#if USE_LAMINAR_VISCOSITY
            laminar_viscosity(acc_a, vab, m_b, rho_a, rho[b], f, r2, P);
#endif
        }
#if USE_WALLS || USE_BODIES
        else if ((USE_WALLS && kind_b == WALL) || (USE_BODIES && kind_b == BODY)) {
            boundary_repulsion(acc_a, m_a, m_b, rab,
                               frame_row(frame_id, original_id, first_boundary, b), F, P);
        }
#endif
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end, [](int) { return true; }, add_pair);
#if USE_GRAVITY
#pragma unroll
    for (int k = 0; k < DIM; ++k) acc_a[k] += P.gravity[k];
#endif
}

#if USE_BODIES
// The sums over the neighbours of body particle a (in cell cell_a): the fluid's reaction
// into acc_a, the contact with walls and other bodies into contact_a (reference/force.py
// body_force_sums).
__device__ __forceinline__ void body_force_sums(
    int a, int cell_a, const REAL* __restrict__ x, const REAL* __restrict__ m,
    const signed char* __restrict__ kind, const int* __restrict__ body_id,
    const int* __restrict__ frame_id, const int* __restrict__ original_id, int first_boundary,
    const SurfaceFrames& F, const int* __restrict__ cell_start,
    const int* __restrict__ cell_end, const Physics& P, const Grid& G, REAL acc_a[DIM],
    REAL contact_a[DIM])
{
    const REAL m_a = particle_mass(m, a, BODY, P);
    const int body_a = body_id[a];
    const int frame_a = frame_row(frame_id, original_id, first_boundary, a);
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        REAL rba[DIM];
        pair_vector(x, a, b, P, rab);
        const int kind_b = kind[b];
        const REAL m_b = particle_mass(m, b, kind_b, P);
        if (kind_b == FLUID) {
            pair_vector(x, b, a, P, rba);
            body_reaction(acc_a, m_a, m_b, rba, frame_a, F, P);
        } else if ((USE_WALLS && kind_b == WALL) || (kind_b == BODY && body_id[b] != body_a)) {
            if (kind_b == BODY) pair_vector(x, b, a, P, rba);
            body_contact(contact_a, m_a, m_b, rab, rba, kind_b == BODY, frame_a,
                         frame_row(frame_id, original_id, first_boundary, b), F, P);
        }
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end, [](int) { return true; }, add_pair);
}
#endif

#if PRESSURE_BODIES
// The sums over the neighbours of body particle a that carries pressure (in cell cell_a):
// the fluid's pressure and viscous forces on it into acc_a, the fluid's pair terms with a
// and b swapped, the extrapolated pressure of wall particles and other bodies' particles
// into acc_a, and the contact springs with them into contact_a (reference/force.py
// body_pressure_sums).
__device__ __forceinline__ void body_pressure_sums(
    int a, int cell_a, const REAL* __restrict__ x, const REAL* __restrict__ v,
    const REAL* __restrict__ rho, const REAL* __restrict__ p, const REAL* __restrict__ m,
    const signed char* __restrict__ kind, const int* __restrict__ body_id,
    const int* __restrict__ cell_start, const int* __restrict__ cell_end,
    const REAL* __restrict__ v_visc, const Physics& P, const Grid& G, REAL acc_a[DIM],
    REAL contact_a[DIM])
{
    const REAL rho_a = rho[a];
    const REAL pa_rho2 = p[a] / (rho_a * rho_a);
    const int body_a = body_id[a];
    REAL va[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) va[k] = v[a * DIM + k];
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        const REAL r2 = pair_vector(x, a, b, P, rab);
        const int kind_b = kind[b];
        REAL vab[DIM];
        REAL vdotr = R(0.0);
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            vab[k] = va[k] - v[b * DIM + k];
            vdotr += vab[k] * rab[k];
        }
        if (kind_b == FLUID) {
            const REAL m_b = particle_mass(m, b, FLUID, P);
            const REAL f = gradient_factor(sqrt(r2), P.inv_h, P.grad_norm);
#if NO_SLIP
            // the fluid's viscous terms with a's no-slip velocity, so that the pair's force is
            // minus the fluid's
            vdotr = R(0.0);
#pragma unroll
            for (int k = 0; k < DIM; ++k) {
                vab[k] = v_visc[a * DIM + k] - v[b * DIM + k];
                vdotr += vab[k] * rab[k];
            }
#endif
            REAL pi_ab = R(0.0);
#if USE_ARTIFICIAL_VISCOSITY
            pi_ab = artificial_viscosity(vdotr, viscous_speed(vdotr, r2, P), rho_a, rho[b], P);
#endif
            momentum(acc_a, m_b, pa_rho2, p[b] / (rho[b] * rho[b]), pi_ab, f, rab);
#if USE_LAMINAR_VISCOSITY
            laminar_viscosity(acc_a, vab, m_b, rho_a, rho[b], f, r2, P);
#endif
        } else if (kind_b == WALL || (kind_b == BODY && body_id[b] != body_a)) {
            // the wall's (or other body's) particles stand in for the fluid beyond them:
            // their extrapolated pressure on a (p_background where no fluid is near)
            const REAL f = gradient_factor(sqrt(r2), P.inv_h, P.grad_norm);
            momentum(acc_a, particle_mass(m, b, kind_b, P), pa_rho2, p[b] / (rho[b] * rho[b]),
                     R(0.0), f, rab);
            contact_spring(contact_a, vab, r2, rab, P);
        }
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end, [](int) { return true; }, add_pair);
}
#endif

// ------------------------------------------------------------------ the stage

extern "C" __global__ void compute_force(
    const REAL* __restrict__ x,             // input: (n, DIM) positions [m], sorted
    const REAL* __restrict__ v,             // input: (n, DIM) velocities [m/s]
    const REAL* __restrict__ rho,           // input: (n,) densities [kg/m^3]
    const REAL* __restrict__ p,             // input: (n,) pressures [Pa]
    const REAL* __restrict__ m,             // input: (n,) masses [kg] (not UNIFORM_MASS)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ body_id,        // input: (n,) body of each body particle (USE_BODIES)
    const int* __restrict__ frame_id,       // input: (n,) frame-table row of each wall/body particle, -1 fluid (USE_WALLS/BODIES, not FRAME_BY_ID)
    const int* __restrict__ original_id,    // input: (n,) scene index of each sorted row (FRAME_BY_ID)
    int first_boundary,                     // input: scene index of the first wall or body particle (FRAME_BY_ID)
    const REAL* __restrict__ normal,        // input: (n_boundary, DIM) boundary normals, frame-table rows
    const REAL* __restrict__ tangent1,      // input: (n_boundary, DIM)
    const REAL* __restrict__ tangent2,      // input: (n_boundary, DIM) (3D)
    const REAL* __restrict__ spacing,       // input: (n_boundary, 2)
    const signed char* __restrict__ curved, // input: (n_boundary,)
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    REAL* __restrict__ acc,                 // output: (n, DIM) [m/s^2], every row
    REAL* __restrict__ contact_acc,         // output: (n, DIM) body contact [m/s^2] (USE_BODIES), every row
    REAL* __restrict__ visc_max,            // output: (n,) max_b |mu_ab| [m/s], every row
    REAL* __restrict__ drho,                // output: (n,) continuity rate (ONE_PASS), every row
    short* __restrict__ n_fluid_neighbours, // output: (n,) fluid neighbours (ONE_PASS), every row
    const REAL* __restrict__ rho_previous,  // input: (n,) rho^{n-1} (DELTA_LAGGED)
    const REAL* __restrict__ v_visc,        // input: (n, DIM) walls' and bodies' no-slip velocity [m/s] (NO_SLIP)
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    // particle a's rows (reference/force.py force_of), every row written
    REAL acc_a[DIM];
    REAL contact_a[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        acc_a[k] = R(0.0);
        contact_a[k] = R(0.0);
    }
    REAL visc_a = R(0.0);
    REAL rate = R(0.0);
    int count = 0;
    const int kind_a = kind[a];
    const Grid G = *grid;
    const int cell_a = cell_of(x, kind, a, G);
    const SurfaceFrames F = {normal, tangent1, tangent2, spacing, curved};
    // one copy of the constants for the whole walk: read through the pointer inside the
    // pair loop, they were loaded again for every pair (11% slower in 3D)
    const Physics P = *phys;
    if (cell_a >= 0 && kind_a == FLUID) {
        fluid_force_sums(a, cell_a, x, v, rho, p, m, kind, rho_previous, frame_id, original_id,
                         first_boundary, F, cell_start, cell_end, v_visc, P, G, acc_a,
                         visc_a, rate, count);
    }
#if PRESSURE_BODIES
    else if (cell_a >= 0 && kind_a == BODY) {
        body_pressure_sums(a, cell_a, x, v, rho, p, m, kind, body_id, cell_start, cell_end,
                           v_visc, P, G, acc_a, contact_a);
    }
#elif USE_BODIES
    else if (cell_a >= 0 && kind_a == BODY) {
        body_force_sums(a, cell_a, x, m, kind, body_id, frame_id, original_id, first_boundary,
                        F, cell_start, cell_end, P, G, acc_a, contact_a);
    }
#endif
#if ONE_PASS && USE_DBC
    else if (cell_a >= 0 && kind_a == WALL) {
        // a dynamic boundary particle's continuity rate, which compute_density_rate sums
        // otherwise (its own walk: a wall has no force)
        rate = wall_density_rate(x, v, m, kind, cell_a, cell_start, cell_end, P, G, a);
    }
#endif
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        acc[a * DIM + k] = acc_a[k];
#if USE_BODIES
        contact_acc[a * DIM + k] = contact_a[k];
#endif
    }
    visc_max[a] = visc_a;
#if ONE_PASS
    // every row, zero where the particle has no fluid neighbour sum (walls, bodies, dropped
    // particles): drho and n_fluid_neighbours have one buffer, not gathered (gpu/layout.py)
    drho[a] = rate;
    n_fluid_neighbours[a] = (short)count;
#endif
}
