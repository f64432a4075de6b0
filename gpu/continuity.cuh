// continuity.cuh: the density pair terms (reference/density.py, same names, same order),
// shared by compute_density_rate (density.cu) and the one-pass compute_force (force.cu,
// ONE_PASS), so each equation is written once (docs/theory.md sections 2 and 5):
//   summation          rho_a = sum_b m_b W_ab                         (Monaghan 1992)
//   continuity         drho_a/dt += m_b v_ab . grad_a W_ab            (Monaghan 1992)
//   density_diffusion  + delta h c0 V_b 2 (rho_a - rho_b) r_ab . grad W / r^2  (USE_DELTA;
//                      Molteni & Colagrossi 2009), the density difference less its
//                      hydrostatic part with DELTA_HYDROSTATIC (Fourtakas et al. 2019)
//   shifting_gradient  V_b [1 + 0.2 (W_ab/W(dx))^4] grad_a W_ab      (Sun et al. 2017)
// f = dW/dr / r, so grad_a W_ab = f r_ab; vdotr = v_ab . r_ab. With USE_DBC also a wall
// particle's whole rate (wall_density_rate), summed by compute_density_rate or, under
// ONE_PASS, by compute_force.
#pragma once
#include "sph.cuh"

// rho_sum + m_b W_ab, W at q = r_ab / h
__device__ __forceinline__ REAL summation(REAL rho_sum, REAL m_b, REAL q, const Physics& P) {
    return rho_sum + m_b * kernel_w(q, P.alpha_d);
}

// rate + m_b v_ab . grad_a W_ab; also the whole term of a pair with a dynamic boundary
// particle (Crespo et al. 2007: no diffusion with it)
__device__ __forceinline__ REAL continuity(REAL rate, REAL vdotr, REAL f, REAL m_b) {
    return rate + m_b * vdotr * f;
}

// rate + delta h c0 V_b 2 (rho_a - rho_b) f, V_b = m_b / rho_b: the difference is taken of
// diffused_a, diffused_b: rho_a, rho_b, or with DELTA_LAGGED (force.cu, ONE_PASS) the
// previous step's densities, which damp the three-level step's odd-even mode instead of
// feeding it (reference/density.py density_diffusion)
__device__ __forceinline__ REAL density_diffusion(REAL rate, REAL f, REAL volume_b,
                                                  REAL diffused_a, REAL diffused_b,
                                                  const REAL* rab, const Physics& P) {
    REAL difference = diffused_a - diffused_b;
#if DELTA_HYDROSTATIC
    REAL g_dot_r = R(0.0);
#pragma unroll
    for (int k = 0; k < DIM; ++k) g_dot_r += P.gravity[k] * rab[k];
    difference -= P.rho0 * (pow(R(1.0) + P.rho0 * g_dot_r / P.B, R(1.0) / P.gamma) - R(1.0));
#endif
    return rate + P.diffusion * volume_b * R(2.0) * difference * f;
}

// gradient += V_b [1 + R (W_ab/W(dx))^n] grad_a W_ab, R = 0.2, n = 4
__device__ __forceinline__ void shifting_gradient(REAL gradient[DIM], REAL m_b, REAL rho_b,
                                                  REAL r, REAL q, const REAL rab[DIM],
                                                  const Physics& P) {
    REAL ratio = kernel_w(q, P.alpha_d) / P.w_dx;
    REAL ratio2 = ratio * ratio;  // ratio**4 by squaring, as Numba computes it
    REAL weight = (m_b / rho_b) * (R(1.0) + R(0.2) * (ratio2 * ratio2)) *
                  gradient_factor(r, P.inv_h, P.grad_norm);
#pragma unroll
    for (int k = 0; k < DIM; ++k) gradient[k] += weight * rab[k];
}

#if USE_DBC
// The continuity rate of dynamic boundary particle a, in cell cell_a (Crespo et al. 2007):
// drho_a/dt = sum over fluid b of m_b v_ab . grad_a W_ab (reference/density.py
// wall_density_rate). A wall's density rises as fluid presses towards it, and its Tait
// pressure pushes the fluid back.
__device__ REAL wall_density_rate(
    const REAL* __restrict__ x, const REAL* __restrict__ v, const REAL* __restrict__ m,
    const signed char* __restrict__ kind, int cell_a, const int* __restrict__ cell_start,
    const int* __restrict__ cell_end, const Physics& P, const Grid& G, int a)
{
    REAL va[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) va[k] = v[a * DIM + k];
    REAL rate = R(0.0);
    auto add_pair = [&](int b) {
        REAL rab[DIM];
        const REAL r2 = pair_vector(x, a, b, P, rab);
        const REAL f = gradient_factor(sqrt(r2), P.inv_h, P.grad_norm);
        REAL vdotr = R(0.0);
#pragma unroll
        for (int k = 0; k < DIM; ++k) vdotr += (va[k] - v[b * DIM + k]) * rab[k];
        rate = continuity(rate, vdotr, f, particle_mass(m, b, FLUID, P));
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end,
              [&](int b) { return kind[b] == FLUID; }, add_pair);
    return rate;
}
#endif
