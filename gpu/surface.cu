// surface.cu: find_surface (reference/surface.py), one kernel, one thread per particle:
//   find_surface  free-surface flags of the fluid particles (Marrone et al. 2010)
// Step 1: B_a = sum_b V_b (-dW/dr / r) x_ab (x) x_ab over every neighbour kind; lambda_min(B)
// <= 0.2: surface, > 0.75: interior (Sylvester's criterion on B - c I). Step 2, in between:
// n = -adj(B) sum_b V_b grad_a W_ab, normalised; surface iff no neighbour lies in the scan
// region about n (|x_ab| < sqrt(2) h: angle(x_ba, n) < pi/4; else |x_b - x_T| < h, x_T =
// x_a + h n). Same operations in the same order as the reference, so float64 flags agree.
// Defines: those of sph.cuh (REAL, DIM, PERIODIC_MASK, KERNEL_WENDLAND).
#include "sph.cuh"

#define LAMBDA_SURFACE 0.2   // reference/surface.py LAMBDA_SURFACE
#define LAMBDA_INTERIOR 0.75 // reference/surface.py LAMBDA_INTERIOR
#define SQRT2 1.4142135623730951

// True iff every eigenvalue of the symmetric matrix b exceeds c (leading minors of b - c I).
__device__ __forceinline__ bool eigenvalues_above(REAL b[DIM][DIM], REAL c) {
    REAL m00 = b[0][0] - c;
    if (!(m00 > R(0.0))) return false;
    REAL m11 = b[1][1] - c;
    REAL minor2 = m00 * m11 - b[0][1] * b[0][1];
    if (!(minor2 > R(0.0))) return false;
#if DIM == 3
    REAL m22 = b[2][2] - c;
    REAL det = (m00 * (m11 * m22 - b[1][2] * b[1][2])
                - b[0][1] * (b[0][1] * m22 - b[1][2] * b[0][2])
                + b[0][2] * (b[0][1] * b[1][2] - m11 * b[0][2]));
    return det > R(0.0);
#else
    return true;
#endif
}

// out = adj(b) g (adj(b) = det(b) b^-1) for a symmetric matrix b.
__device__ __forceinline__ void adjugate_times(REAL b[DIM][DIM], const REAL g[DIM],
                                               REAL out[DIM]) {
#if DIM == 2
    out[0] = b[1][1] * g[0] - b[0][1] * g[1];
    out[1] = b[0][0] * g[1] - b[0][1] * g[0];
#else
    REAL c00 = b[1][1] * b[2][2] - b[1][2] * b[1][2];
    REAL c01 = b[0][2] * b[1][2] - b[0][1] * b[2][2];
    REAL c02 = b[0][1] * b[1][2] - b[0][2] * b[1][1];
    REAL c11 = b[0][0] * b[2][2] - b[0][2] * b[0][2];
    REAL c12 = b[0][1] * b[0][2] - b[0][0] * b[1][2];
    REAL c22 = b[0][0] * b[1][1] - b[0][1] * b[0][1];
    out[0] = c00 * g[0] + c01 * g[1] + c02 * g[2];
    out[1] = c01 * g[0] + c11 * g[1] + c12 * g[2];
    out[2] = c02 * g[0] + c12 * g[1] + c22 * g[2];
#endif
}

extern "C" __global__ void find_surface(
    const REAL* __restrict__ x,             // input: (n, DIM) positions [m], sorted
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const int* __restrict__ original_id,    // input: (n,) scene index of each sorted row
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    REAL volume,                            // input: particle volume dx^DIM [m^DIM]
    signed char* __restrict__ surface,      // output: (n,) 1 = free surface, SCENE order
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    const int scene_a = original_id[a];
    surface[scene_a] = 0;
    const Grid G = *grid;
    // the cell of a's position now: where an integrator moved the particles after its last
    // build_table (predictor-corrector, verlet-dualsphysics) the reference walks from the
    // cell of that table instead, and a particle that crossed into the next cell since may
    // see a neighbour more or less; after velocity Verlet's steps the two are the same
    const int cell_a = cell_of(x, kind, a, G);
    if (kind[a] != FLUID || cell_a < 0) return;
    const Physics P = *phys;
    const REAL h = P.h;
    const REAL near2 = R(2.0) * h * h;  // (sqrt(2) h)^2
    REAL b_matrix[DIM][DIM];
    REAL gradient[DIM];
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        gradient[k] = R(0.0);
#pragma unroll
        for (int m = 0; m < DIM; ++m) b_matrix[k][m] = R(0.0);
    }
    REAL rab[DIM];
    int centre[3];
    cell_coords(cell_a, G, centre);
    // step 1: B_a = sum_b V_b (-dW/dr / r) x_ab (x) x_ab and sum_b V_b grad_a W_ab
    for (int c = 0; c < NEIGHBOUR_CELLS; ++c) {
        int cell = neighbour_cell(G, centre, c);
        if (cell < 0) continue;
        int start = cell_start[cell];
        if (start < 0) continue;
        int end = cell_end[cell];
        for (int b = start; b < end; ++b) {
            if (b == a) continue;
            REAL r2 = pair_vector(x, a, b, P, rab);
            if (!(r2 < P.support2 && r2 > R(0.0))) continue;
            REAL r = sqrt(r2);
            REAL f = gradient_factor(r, P.inv_h, P.grad_norm);
#pragma unroll
            for (int k = 0; k < DIM; ++k) {
                gradient[k] += f * rab[k];  // grad_a W_ab = dW/dr x_ab / r
#pragma unroll
                for (int m = 0; m < DIM; ++m) b_matrix[k][m] -= f * rab[k] * rab[m];
            }
        }
    }
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        gradient[k] *= volume;
#pragma unroll
        for (int m = 0; m < DIM; ++m) b_matrix[k][m] *= volume;
    }
    if (!eigenvalues_above(b_matrix, R(LAMBDA_SURFACE))) {
        surface[scene_a] = 1;
        return;
    }
    if (eigenvalues_above(b_matrix, R(LAMBDA_INTERIOR))) return;
    // step 2: n = nu / |nu|, nu = -adj(B) sum_b V_b grad_a W_ab; scan the umbrella
    REAL nu[DIM];
    adjugate_times(b_matrix, gradient, nu);
    REAL norm2 = R(0.0);
#pragma unroll
    for (int k = 0; k < DIM; ++k) {
        nu[k] = -nu[k];
        norm2 += nu[k] * nu[k];
    }
    if (!(norm2 > R(0.0))) return;  // no open direction
    const REAL norm = sqrt(norm2);
#pragma unroll
    for (int k = 0; k < DIM; ++k) nu[k] /= norm;
    for (int c = 0; c < NEIGHBOUR_CELLS; ++c) {
        int cell = neighbour_cell(G, centre, c);
        if (cell < 0) continue;
        int start = cell_start[cell];
        if (start < 0) continue;
        int end = cell_end[cell];
        for (int b = start; b < end; ++b) {
            if (b == a) continue;
            REAL r2 = pair_vector(x, a, b, P, rab);  // rab = x_a - x_b
            if (!(r2 < P.support2 && r2 > R(0.0))) continue;
            bool covered;
            if (r2 < near2) {
                // angle(x_b - x_a, n) < pi/4: sqrt(2) n . x_ba > |x_ba|
                REAL along = R(0.0);
#pragma unroll
                for (int k = 0; k < DIM; ++k) along -= nu[k] * rab[k];
                covered = R(SQRT2) * along > sqrt(r2);
            } else {
                // |x_b - x_T| < h, x_b - x_T = x_ba - h n
                REAL d2 = R(0.0);
#pragma unroll
                for (int k = 0; k < DIM; ++k) {
                    REAL d = -rab[k] - h * nu[k];
                    d2 += d * d;
                }
                covered = d2 < h * h;
            }
            if (covered) return;  // interior
        }
    }
    surface[scene_a] = 1;
}
