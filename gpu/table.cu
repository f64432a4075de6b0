// table.cu: build_table, the poster's GPU method (after the CUDA Samples `particles`:
// calcHash, sort, reorderDataAndFindCellStart). One kernel per job:
//   calc_hash        cell hash and sort key per particle (wrap, drop)
//   (sort)           the keys sorted in place on the device (gpu/table.py)
//   reorder_data     gather every per-particle array into the sorted order
//   find_cell_range  first and one-past-last sorted position of each cell
//   watch            the first fault, by original index
//   largest_displacement  how far the particles have moved since the table was built
//                    (a table skin keeps the table while that is under half the skin)
//   count_pairs, list_pairs   the neighbour pairs, for tests
// The state stays in sorted order between steps (DualSPHysics style); `original_id` maps a
// sorted position back to the particle's index in the scene.
#include "sph.cuh"

extern "C" __global__ void calc_hash(
    REAL* __restrict__ x,                    // input/output: (n, DIM) positions, wrapped on periodic axes
    REAL* __restrict__ v,                    // input/output: (n, DIM) velocities (zeroed for dropped particles)
    signed char* __restrict__ kind,          // input/output: (n,) FLUID/WALL/BODY/LOST (dropped -> LOST)
    const int* __restrict__ original_id,     // input: (n,) index of each particle in the scene
    long long* __restrict__ sort_key,        // output: (n,) cell hash * n + original_id (outside: last)
    int* __restrict__ lost_count,            // input/output: particles dropped so far
    const Grid* __restrict__ grid,           // input: the cell grid
    int drop,                                // input: 1 = on_leave 'drop'
    int n)                                   // input: particle count
{
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    const Grid G = *grid;
#if PERIODIC_MASK
    // x = lo + (x - lo) mod L, the floor-mod of Python (reference/periodic.py wrap_into_box)
    for (int k = 0; k < DIM; ++k) {
        if (PERIODIC_MASK & (1 << k)) {
            double m = fmod((double)x[i * DIM + k] - G.lo[k], G.box_length[k]);
            if (m != 0.0 && m < 0.0) m += G.box_length[k];
            REAL wrapped = (REAL)(G.lo[k] + m);
            // rounding (to float32 above all) can put lo + m on hi itself, which is lo on
            // this axis: take lo, as the reference does
            if ((double)wrapped >= G.lo[k] + G.box_length[k]) wrapped = (REAL)G.lo[k];
            x[i * DIM + k] = wrapped;
        }
    }
#endif
    int hash = -1;
    if (kind[i] != LOST) {
        hash = cell_hash_of(x, i, G);
        if (hash < 0 && drop && kind[i] == FLUID) {
            // on_leave='drop' (reference/watch.py drop_outside)
            kind[i] = LOST;
            for (int k = 0; k < DIM; ++k) v[i * DIM + k] = R(0.0);
            atomicAdd(lost_count, 1);
        }
    }
    // outside the grid: after every cell
    long long bucket = hash < 0 ? (long long)G.n_cells : (long long)hash;
    sort_key[i] = bucket * (long long)n + (long long)original_id[i];
}

// Row i of the new order takes the particle of the i-th smallest key: its original index is
// key mod n, and where that particle is stored now is sorted_index[key mod n] (written by
// the last find_cell_range; the scene order, arange, before the first sort). So only the
// keys are sorted (in place), with no permutation array beside them: 8 bytes a particle
// sorted instead of 16, and no order array or key copy held through the sort.
extern "C" __global__ void reorder_data(
    const long long* __restrict__ sorted_key,       // input: (n,) the sort keys, ascending
    const int* __restrict__ sorted_index,           // input: (n,) present row of each original index
    const unsigned long long* __restrict__ sources, // input: (n_arrays,) device addresses of the arrays, unsorted
    const unsigned long long* __restrict__ targets, // output: (n_arrays,) device addresses of their sorted copies
    const int* __restrict__ row_words,              // input: (n_arrays,) words per particle of each array
    const int* __restrict__ word_bytes,             // input: (n_arrays,) 1, 4 or 8
    int n)                                          // input: particle count
{
    const int array = blockIdx.y;
    const int words = row_words[array];
    const int bytes = word_bytes[array];
    for (int i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
        const long long from = sorted_index[sorted_key[i] % n];
        if (bytes == 8) {
            const unsigned long long* s = (const unsigned long long*)sources[array];
            unsigned long long* t = (unsigned long long*)targets[array];
            for (int w = 0; w < words; ++w) t[(long long)i * words + w] = s[from * words + w];
        } else if (bytes == 4) {
            const unsigned int* s = (const unsigned int*)sources[array];
            unsigned int* t = (unsigned int*)targets[array];
            for (int w = 0; w < words; ++w) t[(long long)i * words + w] = s[from * words + w];
        } else {
            const unsigned char* s = (const unsigned char*)sources[array];
            unsigned char* t = (unsigned char*)targets[array];
            for (int w = 0; w < words; ++w) t[(long long)i * words + w] = s[from * words + w];
        }
    }
}

// Each cell's range and the sorted position of each particle. The cell of a sorted row is
// recomputed from its position (sph.cuh cell_of), here and in every kernel after it: the
// same x, so the same cell that calc_hash found before the sort.
extern "C" __global__ void find_cell_range(
    const REAL* __restrict__ x,             // input: (n, DIM) sorted positions
    const signed char* __restrict__ kind,   // input: (n,) sorted kinds
    const int* __restrict__ original_id,    // input: (n,) sorted original indices
    const Grid* __restrict__ grid,          // input: the cell grid
    int* __restrict__ cell_start,           // output: (n_cells,) first sorted position per cell (-1: empty, preset)
    int* __restrict__ cell_end,             // output: (n_cells,) one past the last
    int* __restrict__ sorted_index,         // output: (n,) sorted position of each original index
    int n)                                  // input: particle count
{
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    const Grid G = *grid;
    sorted_index[original_id[i]] = i;
    const int hash = cell_of(x, kind, i, G);
    if (hash < 0) return;
    if (i == 0 || cell_of(x, kind, i - 1, G) != hash) cell_start[hash] = i;
    if (i == n - 1 || cell_of(x, kind, i + 1, G) != hash) cell_end[hash] = i + 1;
}

extern "C" __global__ void watch(
    const REAL* __restrict__ x,             // input: (n, DIM)
    const REAL* __restrict__ v,             // input: (n, DIM)
    const REAL* __restrict__ rho,           // input: (n,)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ original_id,    // input: (n,)
    const Physics* __restrict__ phys,       // input: rho0, density_band
    const Grid* __restrict__ grid,          // input: the cell grid
    unsigned long long* __restrict__ fault, // input/output: the fault record (atomicMin)
    int n)                                  // input: particle count
{
    // reference/watch.py first_fault, per particle: NaN/Inf, density band, outside the grid
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n || kind[i] == LOST) return;
    int code = NO_FAULT;
    for (int k = 0; k < DIM; ++k) {
        if (!(isfinite(x[i * DIM + k]) && isfinite(v[i * DIM + k]))) code = NOT_FINITE;
    }
    if (code == NO_FAULT && kind[i] == FLUID) {
        if (!isfinite(rho[i])) {
            code = NOT_FINITE;
        } else if (fabs(rho[i] / phys->rho0 - R(1.0)) > phys->density_band) {
            code = DENSITY_OUT_OF_BAND;
        }
    }
    if (code == NO_FAULT && cell_of(x, kind, i, *grid) < 0) code = LEFT_DOMAIN;
    if (code != NO_FAULT) record_fault(fault, original_id[i], code);
}

// With a table skin (twinsph/grid.py): the farthest any active particle has moved since
// the table was built, squared, into *largest2 as the bits of a double (non-negative
// doubles order as their bits do, so atomicMax on the bits is the max), or +inf if one
// now lies outside the grid or is not finite (reference/table.py largest_displacement).
// In float64 whatever REAL is, as the reference measures it. *largest2 is zeroed before.
#define DISPLACEMENT_THREADS 256
extern "C" __global__ void largest_displacement(
    const REAL* __restrict__ x,             // input: (n, DIM) positions now
    const REAL* __restrict__ x_built,       // input: (n, DIM) positions at the last build
    const signed char* __restrict__ kind,   // input: (n,)
    const Grid* __restrict__ grid,          // input: the cell grid
    unsigned long long* __restrict__ largest2,  // input/output: () max squared move [m^2]
    int n)                                  // input: particle count
{
    __shared__ double block_s[DISPLACEMENT_THREADS];
    const Grid G = *grid;
    double largest = 0.0;
    for (int i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
        if (kind[i] == LOST) continue;
        if (cell_hash_of(x, i, G) < 0) {
            largest = __longlong_as_double(0x7ff0000000000000LL);  // +inf (NVRTC has no INFINITY)
            continue;
        }
        double d2 = 0.0;
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            double d = (double)x[i * DIM + k] - (double)x_built[i * DIM + k];
            d2 += d * d;
        }
        if (d2 > largest) largest = d2;
    }
    block_s[threadIdx.x] = largest;
    __syncthreads();
    for (int half = DISPLACEMENT_THREADS / 2; half > 0; half /= 2) {
        if (threadIdx.x < half && block_s[threadIdx.x + half] > block_s[threadIdx.x])
            block_s[threadIdx.x] = block_s[threadIdx.x + half];
        __syncthreads();
    }
    if (threadIdx.x == 0 && block_s[0] > 0.0)
        atomicMax(largest2, (unsigned long long)__double_as_longlong(block_s[0]));
}

// Pairs a != b with r_ab < 2h through the table (reference/table.py table_pairs); a lies
// in cell `cell`.
__device__ __forceinline__ int walk_pairs(
    const REAL* __restrict__ x, int cell_a, const int* __restrict__ cell_start,
    const int* __restrict__ cell_end, const int* __restrict__ original_id, const Physics& P,
    const Grid& G, int a, long long* __restrict__ pairs, long long offset) {
    int count = 0;
    int centre[3];
    cell_coords(cell_a, G, centre);
    REAL rab[DIM];
    for (int c = 0; c < NEIGHBOUR_CELLS; ++c) {
        int cell = neighbour_cell(G, centre, c);
        if (cell < 0) continue;
        int start = cell_start[cell];
        if (start < 0) continue;
        int end = cell_end[cell];
        for (int b = start; b < end; ++b) {
            if (b == a) continue;
            if (pair_vector(x, a, b, P, rab) < P.support2) {
                if (pairs) {
                    pairs[2 * (offset + count)] = original_id[a];
                    pairs[2 * (offset + count) + 1] = original_id[b];
                }
                ++count;
            }
        }
    }
    return count;
}

extern "C" __global__ void count_pairs(
    const REAL* __restrict__ x,             // input: (n, DIM)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const int* __restrict__ original_id,    // input: (n,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    long long* __restrict__ counts,         // output: (n,) pairs of each particle
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    counts[a] = 0;
    const Grid G = *grid;
    const int cell_a = cell_of(x, kind, a, G);
    if (cell_a < 0) return;
    counts[a] = walk_pairs(x, cell_a, cell_start, cell_end, original_id, *phys, G, a, nullptr,
                           0);
}

extern "C" __global__ void list_pairs(
    const REAL* __restrict__ x,             // input: (n, DIM)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ cell_start,     // input: (n_cells,)
    const int* __restrict__ cell_end,       // input: (n_cells,)
    const int* __restrict__ original_id,    // input: (n,)
    const Physics* __restrict__ phys,       // input
    const Grid* __restrict__ grid,          // input
    const long long* __restrict__ first,    // input: (n,) exclusive prefix sum of the counts
    long long* __restrict__ pairs,          // output: (P, 2) original indices (a, b)
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
    const Grid G = *grid;
    const int cell_a = cell_of(x, kind, a, G);
    if (cell_a < 0) return;
    walk_pairs(x, cell_a, cell_start, cell_end, original_id, *phys, G, a, pairs, first[a]);
}
