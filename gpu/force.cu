// force.cu: compute_force (reference/force.py), one thread per particle.
//
// Fluid particle a, over fluid neighbours b (Monaghan 1992; FORMULAS.md 4 and 11):
//   dv_a/dt = - sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) grad_a W_ab
//             + sum_b m_b 4 nu (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2)) v_ab
//             + sum_k m_k/(m_a + m_k) Gamma chi n_k   (walls and bodies, Monaghan 2005)
//             + g
//   Pi_ab = -alpha c0 mu_ab / rho_ab,  mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2) if v_ab . r_ab < 0
// Body particle k: the reaction of the fluid in `acc`, walls and other bodies in `contact_acc`.
// The surface frames (normal, tangents, spacing, curved) are rows of the frame table, one per
// wall or body particle, found through frame_row (sph.cuh, gpu/layout.py FRAME).
// Defines: USE_WALLS, USE_BODIES, USE_ARTIFICIAL_VISCOSITY, USE_LAMINAR_VISCOSITY,
// USE_GRAVITY; a scene without walls or bodies carries no boundary code at all.
// ONE_PASS (integrator 'verlet-dualsphysics'): the same pass also sums the continuity rate
// of each fluid particle and counts its fluid neighbours (continuity.cuh, with USE_DELTA and
// DELTA_HYDROSTATIC as in density.cu), which compute_density_rate does otherwise: the
// pressure gradient and the density rate then cost one walk over the neighbours, not two.
// DELTA_LAGGED (scene delta_lagged): the diffusion from rho^{n-1} (rho_previous).
// USE_DBC (boundary 'dbc'): wall particles are pressure neighbours of the fluid, with their
// own density and pressure, and USE_WALLS is off (no Monaghan force, no frame table); with
// ONE_PASS the pass also sums each wall particle's continuity rate.
#include "sph.cuh"
#if ONE_PASS
#include "continuity.cuh"
#endif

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
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    REAL acc_a[DIM];
    REAL contact_a[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        acc_a[k] = R(0.0);
        contact_a[k] = R(0.0);
    }
    REAL visc_a = R(0.0);
#if ONE_PASS
    REAL rate = R(0.0);
    int count = 0;
#endif
    const int kind_a = kind[a];
    const Grid G = *grid;
    const int cell_a = cell_of(x, kind, a, G);
    bool active = cell_a >= 0 && kind_a != WALL;
#if !USE_BODIES
    active = active && kind_a == FLUID;
#endif
    if (active) {
        const Physics P = *phys;
        const REAL h = P.h;
        const bool is_fluid = kind_a == FLUID;
        const REAL rho_a = rho[a];
        const REAL m_a = particle_mass(m, a, kind_a, P);
        const REAL pa_rho2 = p[a] / (rho_a * rho_a);
        REAL va[DIM];
#pragma unroll
        for (int k = 0; k < DIM; ++k) va[k] = v[a * DIM + k];
#if USE_BODIES
        const int body_a = body_id[a];
        // a body particle's frame row
        const int frame_a = is_fluid ? -1 : frame_row(frame_id, original_id, first_boundary, a);
#endif
        // One pair inside the support: b, the neighbour (sorted row).
        auto add_pair = [&](int b) {
            REAL rab[DIM];
            const REAL r2 = pair_vector(x, a, b, P, rab);
            const int kind_b = kind[b];
            const REAL m_b = particle_mass(m, b, kind_b, P);
            bool pressure_pair = kind_b == FLUID;
#if USE_DBC
            // a dynamic boundary particle is a pressure neighbour like a fluid one, at
            // rest, with its own density and pressure (Crespo et al. 2007)
            pressure_pair = pressure_pair || kind_b == WALL;
#endif
            if (is_fluid && pressure_pair) {
                REAL r = sqrt(r2);
                REAL f = gradient_factor(r, P.inv_h, P.grad_norm);
                REAL vdotr = R(0.0);
#pragma unroll
                for (int k = 0; k < DIM; ++k) vdotr += (va[k] - v[b * DIM + k]) * rab[k];
#if ONE_PASS
#if USE_DBC
                if (kind_b == WALL) {
                    // a dynamic boundary particle: the continuity term alone, as in
                    // compute_density_rate (continuity.cuh wall_continuity_term)
                    rate += m_b * vdotr * f;
                } else
#endif
                {
                    ++count;
#if DELTA_LAGGED
                    add_continuity_pair(rate, vdotr, f, m_b, rho_a, rho[b],
                                        rho_previous[a], rho_previous[b], rab, P);
#else
                    add_continuity_pair(rate, vdotr, f, m_b, rho_a, rho[b], rho_a, rho[b],
                                        rab, P);
#endif
                }
#endif
                REAL mu = h * vdotr / (r2 + P.eta2);
                if (fabs(mu) > visc_a) visc_a = fabs(mu);
                // pressure, with artificial viscosity on approach (Monaghan 1992)
                REAL coeff = pa_rho2 + p[b] / (rho[b] * rho[b]);
#if USE_ARTIFICIAL_VISCOSITY
                if (vdotr < R(0.0)) coeff += -P.alpha * P.c0 * mu / (R(0.5) * (rho_a + rho[b]));
#endif
                REAL scale = -m_b * coeff * f;
#pragma unroll
                for (int k = 0; k < DIM; ++k) acc_a[k] += scale * rab[k];
#if USE_LAMINAR_VISCOSITY
                // Morris et al. (1997), Lo & Shao (2002): r_ab . grad W = f r^2
                REAL lam = m_b * R(4.0) * P.nu * f * r2 / ((rho_a + rho[b]) * (r2 + P.eta2));
#pragma unroll
                for (int k = 0; k < DIM; ++k) acc_a[k] += lam * (va[k] - v[b * DIM + k]);
#endif
            }
#if USE_WALLS || USE_BODIES
            else if (is_fluid) {
                bool boundary = false;
#if USE_WALLS
                boundary = boundary || kind_b == WALL;
#endif
#if USE_BODIES
                boundary = boundary || kind_b == BODY;
#endif
                if (boundary) {
                    const int frame_b = frame_row(frame_id, original_id, first_boundary, b);
                    REAL strength = boundary_strength(rab, frame_b, normal, tangent1,
                                                      tangent2, spacing, curved, h,
                                                      P.beta_wall);
                    if (strength != R(0.0)) {
                        REAL scale = m_b / (m_a + m_b) * strength;
#pragma unroll
                        for (int k = 0; k < DIM; ++k)
                            acc_a[k] += scale * normal[frame_b * DIM + k];
                    }
                }
            }
#endif
#if USE_BODIES
            else if (kind_b == FLUID) {
                // body particle a: minus the force its surface exerts on fluid particle b
                REAL rba[DIM];
                pair_vector(x, b, a, P, rba);
                REAL strength = boundary_strength(rba, frame_a, normal, tangent1, tangent2,
                                                  spacing, curved, h, P.beta_wall);
                if (strength != R(0.0)) {
                    REAL scale = m_b / (m_b + m_a) * strength;
#pragma unroll
                    for (int k = 0; k < DIM; ++k) acc_a[k] -= scale * normal[frame_a * DIM + k];
                }
            } else if (
#if USE_WALLS
                kind_b == WALL ||
#endif
                (kind_b == BODY && body_id[b] != body_a)) {
                // body-wall and body-body contact, the same law both ways
                const int frame_b = frame_row(frame_id, original_id, first_boundary, b);
                REAL push = boundary_strength(rab, frame_b, normal, tangent1, tangent2,
                                              spacing, curved, h, P.beta_wall);
                REAL scale = m_b / (m_a + m_b);
#pragma unroll
                for (int k = 0; k < DIM; ++k)
                    contact_a[k] += scale * push * normal[frame_b * DIM + k];
                if (kind_b == BODY) {
                    REAL rba[DIM];
                    pair_vector(x, b, a, P, rba);
                    REAL back = boundary_strength(rba, frame_a, normal, tangent1, tangent2,
                                                  spacing, curved, h, P.beta_wall);
#pragma unroll
                    for (int k = 0; k < DIM; ++k)
                        contact_a[k] -= scale * back * normal[frame_a * DIM + k];
                }
            }
#endif
        };
        sum_pairs(x, a, cell_a, G, P, cell_start, cell_end, [](int) { return true; },
                  add_pair);
#if USE_GRAVITY
        if (is_fluid) {
#pragma unroll
            for (int k = 0; k < DIM; ++k) acc_a[k] += P.gravity[k];
        }
#endif
    }
#if ONE_PASS && USE_DBC
    else if (kind_a == WALL && cell_a >= 0) {
        // a dynamic boundary particle's continuity rate, which compute_density_rate sums
        // otherwise (its own walk: a wall has no force)
        rate = wall_density_rate(x, v, m, kind, cell_a, cell_start, cell_end, *phys, G, a);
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
