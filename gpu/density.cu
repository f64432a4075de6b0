// density.cu: compute_density_pressure (reference/density.py), two kernels:
//   compute_density_rate     the pair sums of each fluid particle (one thread each)
//   update_density_pressure  rho from the sum or rho += density_step drho, then Tait
// They are two launches because the continuity rate with delta-SPH reads the neighbours'
// densities, which must all be those of before the update.
// Defines: SUMMATION (density by summation, else continuity), USE_DELTA (delta-SPH),
// DELTA_HYDROSTATIC (its hydrostatic part removed, delta_method 'fourtakas'), USE_SHIFTING
// (Sun et al. 2017 particle shift), USE_DBC (boundary 'dbc': wall particles carry a density
// by continuity and a Tait pressure, Crespo et al. 2007), PRESSURE_WALLS (dbc or adami: the
// walls are continuity neighbours of the fluid), ADAMI and PRESSURE_BODIES (boundary
// 'adami': the walls' and the bodies' pressure extrapolated from the fluid, Adami et al.
// 2012, by a third kernel, wall_pressure, after the fluid's), NO_SLIP (wall_slip 'no-slip':
// wall_pressure also writes their no-slip velocity v_visc, eqs. 22-23), and those of sph.cuh.
#include "sph.cuh"
#include "continuity.cuh"

extern "C" __global__ void compute_density_rate(
    const REAL* __restrict__ x,             // input: (n, DIM) positions [m], sorted
    const REAL* __restrict__ v,             // input: (n, DIM) velocities [m/s]
    const REAL* __restrict__ rho,           // input: (n,) densities [kg/m^3]
    const REAL* __restrict__ m,             // input: (n,) masses [kg] (not UNIFORM_MASS)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    REAL* __restrict__ drho,                // output: (n,) continuity rate [kg/m^3/s] (continuity), every row
    REAL* __restrict__ rho_new,             // output: (n,) summed density (summation)
    short* __restrict__ n_fluid_neighbours, // output: (n,) fluid neighbours in the support, every row
    REAL* __restrict__ shift,               // output: (n, DIM) particle shift [m] (USE_SHIFTING), every row
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    const Grid G = *grid;
    const int cell_a = cell_of(x, kind, a, G);
    if (kind[a] != FLUID || cell_a < 0) {
        // No fluid sums here, but the row is written all the same: drho, n_fluid_neighbours
        // and shift have one buffer that build_table does not gather (gpu/layout.py
        // RECOMPUTED), so until now this row held another particle's values.
#if !SUMMATION
        REAL rate = R(0.0);
#if USE_DBC
        if (kind[a] == WALL && cell_a >= 0)  // a dynamic boundary particle's own rate
            rate = wall_density_rate(x, v, m, kind, cell_a, cell_start, cell_end, *phys, G,
                                     a);
#endif
        drho[a] = rate;
#endif
        n_fluid_neighbours[a] = 0;
#if USE_SHIFTING
#pragma unroll
        for (int k = 0; k < DIM; ++k) shift[a * DIM + k] = R(0.0);
#endif
        return;
    }
    const Physics P = *phys;
    // Summation: rho_a = sum_b m_b W_ab, self included (Monaghan 1992).
    REAL rho_sum = particle_mass(m, a, FLUID, P) * kernel_w(R(0.0), P.alpha_d);
    REAL rate = R(0.0);
    int count = 0;
    REAL gradient_c[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) gradient_c[k] = R(0.0);
    REAL va[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) va[k] = v[a * DIM + k];
    const REAL rho_a = rho[a];
    // One pair inside the support (reference/density.py density_sums): b, a fluid
    // neighbour or a wall or body particle that carries pressure.
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        const REAL r2 = pair_vector(x, a, b, P, rab);
        const REAL r = sqrt(r2);
        REAL vdotr = R(0.0);
#if PRESSURE_WALLS || PRESSURE_BODIES
        if (kind[b] != FLUID) {
            // a wall or body that carries pressure: in the continuity sum with its own
            // velocity, with no diffusion (not a fluid neighbour)
#pragma unroll
            for (int k = 0; k < DIM; ++k) vdotr += (va[k] - v[b * DIM + k]) * rab[k];
            rate = continuity(rate, vdotr, gradient_factor(r, P.inv_h, P.grad_norm),
                              particle_mass(m, b, kind[b], P));
            return;
        }
#endif
        const REAL q = r / P.h;
        const REAL m_b = particle_mass(m, b, FLUID, P);
        ++count;
#if USE_SHIFTING
        shifting_gradient(gradient_c, m_b, rho[b], r, q, rab, P);
#endif
#if SUMMATION
        rho_sum = summation(rho_sum, m_b, q, P);
#else
        const REAL f = gradient_factor(r, P.inv_h, P.grad_norm);
#pragma unroll
        for (int k = 0; k < DIM; ++k) vdotr += (va[k] - v[b * DIM + k]) * rab[k];
        rate = continuity(rate, vdotr, f, m_b);
#if USE_DELTA
        rate = density_diffusion(rate, f, m_b / rho[b], rho_a, rho[b], rab, P);
#endif
#endif
    };
    // fluid neighbours and the walls (PRESSURE_WALLS) and bodies (PRESSURE_BODIES) that
    // carry pressure; the others act through the force only
    auto summed = [&](int b) {
        return kind[b] == FLUID || (PRESSURE_WALLS && kind[b] == WALL)
               || (PRESSURE_BODIES && kind[b] == BODY);
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end, summed, add_pair);
    n_fluid_neighbours[a] = (short)count;
#if USE_SHIFTING
#pragma unroll
    for (int k = 0; k < DIM; ++k) shift[a * DIM + k] = -P.shift_coefficient * gradient_c[k];
#endif
#if SUMMATION
    rho_new[a] = rho_sum;
#else
    drho[a] = rate;
#endif
}

// p = B [(rho/rho0)^gamma - 1] + p_background (Monaghan 1994; docs/theory.md section 2)
__device__ __forceinline__ REAL tait_pressure(REAL rho, const Physics& P) {
    return P.B * (pow(rho / P.rho0, P.gamma) - R(1.0)) + P.p_background;
}

extern "C" __global__ void update_density_pressure(
    const REAL* __restrict__ x,             // input: (n, DIM) positions [m] (their cells)
    REAL* __restrict__ rho,                 // input/output: (n,) densities [kg/m^3]
    REAL* __restrict__ p,                   // output: (n,) pressures [Pa]
    const REAL* __restrict__ drho,          // input: (n,) continuity rate
    const REAL* __restrict__ rho_new,       // input: (n,) summed density (summation)
    const signed char* __restrict__ kind,   // input: (n,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    const double* __restrict__ density_step,  // input: () [s], dt/2 after the drift or 0
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n || cell_of(x, kind, a, *grid) < 0) return;
    const Physics P = *phys;
#if USE_DBC
    if (kind[a] == WALL) {
        // no lower than rho0: a wall that pulled on the fluid would suck it in
        // (DualSPHysics bounds its boundary densities the same way)
        const double step = *density_step;
        if (step != 0.0) rho[a] = fmax(rho[a] + (REAL)step * drho[a], P.rho0);
        p[a] = tait_pressure(rho[a], P);
        return;
    }
#endif
    if (kind[a] != FLUID) return;
#if SUMMATION
    rho[a] = rho_new[a];
#else
    const double step = *density_step;
    if (step != 0.0) rho[a] += (REAL)step * drho[a];
#endif
    p[a] = tait_pressure(rho[a], P);
}

#if NO_SLIP
// v_visc_a = 2 v_a - v~_a, v~_a = sum_f v_f W_af / sum_f W_af (0 where no fluid is near):
// the fluid's Shepard-smoothed velocity around wall or body particle a mirrored about its own,
// the velocity the fluid's viscous terms see of it (Adami, Hu & Adams 2012, eqs. 22-23;
// reference/density.py no_slip_velocity)
__device__ __forceinline__ void no_slip_velocity(REAL* __restrict__ v_visc,
                                                 const REAL* __restrict__ v, int a,
                                                 const REAL velocity_sum[DIM], REAL weights) {
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        const REAL smoothed = weights > R(0.0) ? velocity_sum[k] / weights : R(0.0);
        v_visc[a * DIM + k] = R(2.0) * v[a * DIM + k] - smoothed;
    }
}
#endif

// Wall or body particle a's pressure and density from the fluid around it (Adami, Hu &
// Adams 2012, eq. 27; reference/density.py wall_pressure): p_w = [sum_f p_f W_wf +
// (g - a_w) . sum_f rho_f r_wf W_wf] / sum_f W_wf, a_w = 0 for a wall and the body's
// acceleration for a body's particle; no lower than p_background, and p_background where no
// fluid is near; rho_w from the Tait equation's inverse. Reads only fluid rows and writes
// only wall and body rows, so one launch after update_density_pressure. With NO_SLIP, also
// a's no_slip_velocity from the same weights, and zeros in the v_visc rows of the others
// (every row written: gpu/layout.py RECOMPUTED).
extern "C" __global__ void wall_pressure(
    const REAL* __restrict__ x,             // input: (n, DIM) positions [m], sorted
    const REAL* __restrict__ v,             // input: (n, DIM) velocities [m/s] (NO_SLIP)
    REAL* __restrict__ rho,                 // input/output: (n,) densities (fluid in, walls out)
    REAL* __restrict__ p,                   // input/output: (n,) pressures [Pa]
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ body_id,        // input: (n,) body of each body particle (PRESSURE_BODIES)
    const double* __restrict__ body_acc,    // input: (nb, DIM) each body's acceleration [m/s^2], 0 if fixed
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    REAL* __restrict__ v_visc,              // output: (n, DIM) no-slip velocity [m/s] (NO_SLIP), every row
    int n)                                  // input: particle count
{
#if ADAMI || PRESSURE_BODIES
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    const int kind_a = kind[a];
    const bool carries = (ADAMI && kind_a == WALL) || (PRESSURE_BODIES && kind_a == BODY);
    const Grid G = *grid;
    const int cell_a = carries ? cell_of(x, kind, a, G) : -1;
    if (cell_a < 0) {
#if NO_SLIP
#pragma unroll
        for (int k = 0; k < DIM; ++k) v_visc[a * DIM + k] = R(0.0);
#endif
        return;
    }
    const Physics P = *phys;
    REAL head_g[DIM];  // g - a_w
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        head_g[k] = P.gravity[k];
#if PRESSURE_BODIES
        if (kind_a == BODY) head_g[k] -= (REAL)body_acc[body_id[a] * DIM + k];
#endif
    }
    REAL weights = R(0.0);
    REAL pressure_sum = R(0.0);
    REAL head_sum = R(0.0);  // (g - a_w) . sum_f rho_f r_wf W_wf
#if NO_SLIP
    REAL velocity_sum[DIM];  // sum_f v_f W_wf
#pragma unroll
    for (int k = 0; k < DIM; ++k) velocity_sum[k] = R(0.0);
#endif
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        const REAL r2 = pair_vector(x, a, b, P, rab);
        const REAL w = kernel_w(sqrt(r2) * P.inv_h, P.alpha_d);
        weights += w;
        pressure_sum += p[b] * w;
        REAL g_dot_r = R(0.0);
#pragma unroll
        for (int k = 0; k < DIM; ++k) g_dot_r += head_g[k] * rab[k];
        head_sum += rho[b] * g_dot_r * w;
#if NO_SLIP
#pragma unroll
        for (int k = 0; k < DIM; ++k) velocity_sum[k] += v[b * DIM + k] * w;
#endif
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end,
              [&](int b) { return kind[b] == FLUID; }, add_pair);
    REAL p_w = P.p_background;
    if (weights > R(0.0)) p_w = fmax((pressure_sum + head_sum) / weights, P.p_background);
    p[a] = p_w;
    rho[a] = P.rho0 * pow((p_w - P.p_background) / P.B + R(1.0), R(1.0) / P.gamma);
#if NO_SLIP
    no_slip_velocity(v_visc, v, a, velocity_sum, weights);
#endif
#endif
}
