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
// With USE_DBC also the wall pairs' term (no diffusion with a dynamic boundary particle) and
// a wall particle's whole rate, summed by compute_density_rate or, under ONE_PASS, by
// compute_force.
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

#if USE_DBC
// m_b v_ab . grad_a W_ab of a pair with one dynamic boundary particle, b inside the support
// (sum_pairs hands over no other): the continuity equation's term alone, as DualSPHysics
// sums it for DBC (reference/density.py wall_continuity_term, which also tests the
// distance: its list walk does not). va: particle a's velocity.
__device__ __forceinline__ REAL wall_continuity_term(
    const REAL* __restrict__ x, const REAL va[DIM], const REAL* __restrict__ m, int a, int b,
    int kind_b, const REAL* __restrict__ v, const Physics& P, REAL rab[DIM])
{
    REAL r2 = pair_vector(x, a, b, P, rab);
    REAL f = gradient_factor(sqrt(r2), P.inv_h, P.grad_norm);
    REAL vdotr = R(0.0);
#pragma unroll
    for (int k = 0; k < DIM; ++k) vdotr += (va[k] - v[b * DIM + k]) * rab[k];
    return particle_mass(m, b, kind_b, P) * vdotr * f;
}

// The continuity rate of dynamic boundary particle a, in cell cell_a (Crespo et al. 2007):
// drho_a/dt = sum over fluid b of m_b v_ab . grad_a W_ab (reference/density.py
// wall_density_rates). A wall's density rises as fluid presses towards it, and its Tait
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
        rate += wall_continuity_term(x, va, m, a, b, FLUID, v, P, rab);
    };
    sum_pairs(x, a, cell_a, G, P, cell_start, cell_end,
              [&](int b) { return kind[b] == FLUID; }, add_pair);
    return rate;
}
#endif
