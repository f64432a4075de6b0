// continuity.cuh: the continuity pair term, shared by compute_density_rate (density.cu) and
// the one-pass compute_force (force.cu, ONE_PASS), so the equation is written once:
//   drho_a/dt += m_b v_ab . grad_a W_ab
//              + delta h c0 V_b 2 (rho_a - rho_b) r_ab . grad W / r^2   (USE_DELTA)
// (Molteni & Colagrossi 2009), the density difference less its hydrostatic part
// rho0 [(1 + rho0 g.r_ab / B)^(1/gamma) - 1] with DELTA_HYDROSTATIC (Fourtakas et al. 2019).
// f = dW/dr / r, so grad_a W_ab = f r_ab; vdotr = v_ab . r_ab. The difference is taken of
// diffused_a, diffused_b: rho_a, rho_b, or with DELTA_LAGGED (force.cu, ONE_PASS) the previous
// step's densities, which damp the three-level step's odd-even mode instead of feeding it.
// The two terms are added to `rate` one after the other, in the reference's order
// (reference/density.py add_continuity_pair).
#pragma once
#include "sph.cuh"

__device__ __forceinline__ void add_continuity_pair(
    REAL& rate, REAL vdotr, REAL f, REAL m_b, REAL rho_a, REAL rho_b, REAL diffused_a,
    REAL diffused_b, const REAL* rab, const Physics& P)
{
    rate += m_b * vdotr * f;
#if USE_DELTA
    REAL difference = diffused_a - diffused_b;
#if DELTA_HYDROSTATIC
    {
        REAL g_dot_r = R(0.0);
#pragma unroll
        for (int k = 0; k < DIM; ++k) g_dot_r += P.gravity[k] * rab[k];
        difference -= P.rho0 * (pow(R(1.0) + P.rho0 * g_dot_r / P.B, R(1.0) / P.gamma) - R(1.0));
    }
#endif
    rate += P.diffusion * (m_b / rho_b) * R(2.0) * difference * f;
#endif
}
