// advect.cu: time integration of the fluid and the Monaghan & Kos (1999) time step
// (reference/advect.py, reference/body.py body_time_step).
//   advect             one integrator phase of every fluid particle
//   fluid_time_step    per-block maxima of |a|^2 and visc_max over fluid particles
//   time_step          dt = CFL min(dt_f, dt_cv, dt_body) into a device scalar; commits
//                      the step's first fault
// dt and the clock arrive as device scalars (float64 in either precision): no stage waits
// for the host. Defines: DAMPING (settling phase), USE_SHIFTING, SUMMATION (else continuity),
// PREDICTOR_CORRECTOR, ONE_PASS, USE_BODIES, USE_LAMINAR_VISCOSITY, USE_DBC (with
// ONE_PASS: the dynamic boundary particles' densities too).
#include "sph.cuh"
#if USE_BODIES
#include "rigid.cuh"
#endif

#define KICK 0
#define DRIFT 1
#define PREDICT 2
#define CORRECT 3
#define VERLET_STEP 5
#define VERLET_EULER 6

extern "C" __global__ void advect(
    int phase,                              // input: KICK, DRIFT, PREDICT, CORRECT, VERLET_*
    const double* __restrict__ dt_in,       // input: () time step [s]
    const double* __restrict__ clock,       // input: () simulated time t [s] (damping)
    double damping_time,                    // input: settling phase T [s] (DAMPING)
    REAL* __restrict__ x,                   // input/output: (n, DIM) [m]
    REAL* __restrict__ v,                   // input/output: (n, DIM) [m/s]
    REAL* __restrict__ rho,                 // input/output: (n,) [kg/m^3]
    const REAL* __restrict__ acc,           // input: (n, DIM) last evaluation [m/s^2]
    const REAL* __restrict__ drho,          // input: (n,) last evaluation [kg/m^3/s]
    const REAL* __restrict__ shift,         // input: (n, DIM) particle shift [m] (USE_SHIFTING)
    const signed char* __restrict__ kind,   // input: (n,)
    const int* __restrict__ original_id,    // input: (n,)
    REAL* __restrict__ x_start,             // input/output: (n, DIM) step start (PREDICTOR_CORRECTOR)
    REAL* __restrict__ v_start,             // input/output: (n, DIM) or v^{n-1} (ONE_PASS)
    REAL* __restrict__ rho_start,           // input/output: (n,) or rho^{n-1}
    double largest_move,                    // input: one cell [m]; a longer move is a fault
    REAL rho0,                              // input: [kg/m^3], the walls' floor (USE_DBC)
    unsigned long long* __restrict__ fault, // input/output: the fault record
    int n)                                  // input: particle count
{
    int a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= n) return;
#if USE_DBC && ONE_PASS
    if (kind[a] == WALL && (phase == VERLET_STEP || phase == VERLET_EULER)) {
        // a dynamic boundary particle: its density by the same step, no lower than rho0
        // (velocity Verlet's density stage carries it otherwise); it does not move
        const REAL dt = (REAL)*dt_in;
        const REAL rho_a = rho[a];
        const REAL new_rho = phase == VERLET_EULER ? rho_a + dt * drho[a]
                                                   : rho_start[a] + R(2.0) * dt * drho[a];
        rho_start[a] = rho_a;
        rho[a] = fmax(new_rho, rho0);
        return;
    }
#endif
    if (kind[a] != FLUID) return;
    const double dt64 = *dt_in;
    const REAL dt = (REAL)dt64;
    const REAL half = (REAL)(0.5 * dt64);
    REAL damping = R(1.0);
#if DAMPING
    {
        const double t = *clock;
        if (t < damping_time && phase != DRIFT && phase != PREDICT) {
            // zeta(t) = 10/T (1 - t/T), damping = exp(-zeta share dt) (twinsph.scene)
            const double share = phase == KICK ? 0.5 : 1.0;
            const double rate = 10.0 / damping_time * (1.0 - t / damping_time);
            damping = (REAL)exp(-rate * share * dt64);
        }
    }
#endif
    REAL move2 = R(0.0);
    if (phase == KICK) {
#pragma unroll
        for (int k = 0; k < DIM; ++k)
            v[a * DIM + k] = (v[a * DIM + k] + half * acc[a * DIM + k]) * damping;
    } else if (phase == DRIFT) {
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            REAL step = dt * v[a * DIM + k];
#if USE_SHIFTING
            step += shift[a * DIM + k];
#endif
            x[a * DIM + k] += step;
            move2 += step * step;
        }
    }
#if PREDICTOR_CORRECTOR
    else if (phase == PREDICT) {
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            x_start[a * DIM + k] = x[a * DIM + k];
            v_start[a * DIM + k] = v[a * DIM + k];
            REAL step = half * v[a * DIM + k];
            x[a * DIM + k] += step;
            v[a * DIM + k] += half * acc[a * DIM + k];
            move2 += step * step;
        }
        rho_start[a] = rho[a];
#if !SUMMATION
        rho[a] += half * drho[a];
#endif
    } else {  // CORRECT
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            REAL v_half = v_start[a * DIM + k] + half * acc[a * DIM + k];
            REAL x_half = x_start[a * DIM + k] + half * v_half;
            v[a * DIM + k] = (R(2.0) * v_half - v_start[a * DIM + k]) * damping;
            REAL new_x = R(2.0) * x_half - x_start[a * DIM + k];
#if USE_SHIFTING
            new_x += shift[a * DIM + k];
#endif
            // the whole step's move, from x_start: x itself may have been wrapped across a
            // periodic face at the half step, x_start and new_x are not
            REAL step = new_x - x_start[a * DIM + k];
            x[a * DIM + k] = new_x;
            move2 += step * step;
        }
#if !SUMMATION
        rho[a] = R(2.0) * (rho_start[a] + half * drho[a]) - rho_start[a];
#endif
    }
#endif
#if ONE_PASS
    else if (phase == VERLET_STEP || phase == VERLET_EULER) {
        // x^{n+1} = x^n + dt v^n + dt^2/2 a^n; v^{n+1} = v^{n-1} + 2 dt a^n (or, Euler,
        // v^n + dt a^n); rho likewise (reference/advect.py)
        const bool euler = phase == VERLET_EULER;
#pragma unroll
        for (int k = 0; k < DIM; ++k) {
            const REAL va = v[a * DIM + k];
            const REAL aa = acc[a * DIM + k];
            REAL step = dt * va + half * dt * aa;
            x[a * DIM + k] += step;
            move2 += step * step;
            REAL new_v = euler ? va + dt * aa : v_start[a * DIM + k] + R(2.0) * dt * aa;
            v_start[a * DIM + k] = va;
            v[a * DIM + k] = new_v * damping;
        }
        const REAL rho_a = rho[a];
        rho[a] = euler ? rho_a + dt * drho[a] : rho_start[a] + R(2.0) * dt * drho[a];
        rho_start[a] = rho_a;
    }
#endif
    if (sqrt((double)move2) > largest_move) record_fault(fault, original_id[a], MOVED_TOO_FAR);
}

#define REDUCE_THREADS 256
#define MAX_REDUCE_BLOCKS 1024

extern "C" __global__ void fluid_time_step(
    const REAL* __restrict__ acc,           // input: (n, DIM) [m/s^2]
    const REAL* __restrict__ visc_max,      // input: (n,) [m/s]
    const signed char* __restrict__ kind,   // input: (n,)
    double* __restrict__ block_acc2,        // output: (gridDim.x,) max |a|^2 per block
    double* __restrict__ block_visc,        // output: (gridDim.x,) max visc_max per block
    int n)                                  // input: particle count
{
    // max is exact, so the tree's shape cannot change the result; NaN never wins a `>`,
    // as in the reference's loop
    __shared__ double acc2_s[REDUCE_THREADS];
    __shared__ double visc_s[REDUCE_THREADS];
    double largest_acc2 = 0.0;
    double largest_visc = 0.0;
    for (int a = blockIdx.x * blockDim.x + threadIdx.x; a < n; a += gridDim.x * blockDim.x) {
        if (kind[a] != FLUID) continue;
        double a2 = 0.0;
#pragma unroll
        for (int k = 0; k < DIM; ++k) a2 += (double)acc[a * DIM + k] * (double)acc[a * DIM + k];
        if (a2 > largest_acc2) largest_acc2 = a2;
        if ((double)visc_max[a] > largest_visc) largest_visc = (double)visc_max[a];
    }
    acc2_s[threadIdx.x] = largest_acc2;
    visc_s[threadIdx.x] = largest_visc;
    __syncthreads();
    for (int half = REDUCE_THREADS / 2; half > 0; half /= 2) {
        if (threadIdx.x < half) {
            if (acc2_s[threadIdx.x + half] > acc2_s[threadIdx.x])
                acc2_s[threadIdx.x] = acc2_s[threadIdx.x + half];
            if (visc_s[threadIdx.x + half] > visc_s[threadIdx.x])
                visc_s[threadIdx.x] = visc_s[threadIdx.x + half];
        }
        __syncthreads();
    }
    if (threadIdx.x == 0) {
        block_acc2[blockIdx.x] = acc2_s[0];
        block_visc[blockIdx.x] = visc_s[0];
    }
}

extern "C" __global__ void time_step(
    const double* __restrict__ block_acc2,  // input: (n_blocks,) from fluid_time_step
    const double* __restrict__ block_visc,  // input: (n_blocks,)
    int n_blocks,                           // input: <= MAX_REDUCE_BLOCKS
    double h,                               // input: smoothing length [m]
    double c0,                              // input: sound speed [m/s]
    double cfl,                             // input: Courant number
    double viscous_cap,                     // input: 0.125 h^2 / nu [s] (USE_LAMINAR_VISCOSITY)
#if USE_BODIES
    int n_bodies,                           // input
    const double* __restrict__ mass,        // input: (nb,) [kg]
    const double* __restrict__ inertia,     // input: (nb, 3) [kg m^2]
    const double* __restrict__ quaternion,  // input: (nb, 4)
    const double* __restrict__ force,       // input: (nb, DIM) [N]
    const double* __restrict__ torque,      // input: (nb, 3) [N m]
    const double* __restrict__ contact_force,   // input: (nb, DIM)
    const double* __restrict__ contact_torque,  // input: (nb, 3)
    const double* __restrict__ gravity,     // input: (DIM,) [m/s^2]
    const double* __restrict__ radius,      // input: (nb,) [m]
    const int* __restrict__ fixed,          // input: (nb,)
#endif
    double* __restrict__ dt_out,            // output: () the next time step [s]
    unsigned long long* __restrict__ fault) // input/output: pending -> first fault
{
    __shared__ double acc2_s[MAX_REDUCE_BLOCKS];
    __shared__ double visc_s[MAX_REDUCE_BLOCKS];
    const int t = threadIdx.x;  // blockDim.x == MAX_REDUCE_BLOCKS
    acc2_s[t] = t < n_blocks ? block_acc2[t] : 0.0;
    visc_s[t] = t < n_blocks ? block_visc[t] : 0.0;
    __syncthreads();
    for (int half = MAX_REDUCE_BLOCKS / 2; half > 0; half /= 2) {
        if (t < half) {
            if (acc2_s[t + half] > acc2_s[t]) acc2_s[t] = acc2_s[t + half];
            if (visc_s[t + half] > visc_s[t]) visc_s[t] = visc_s[t + half];
        }
        __syncthreads();
    }
    if (t != 0) return;
    // dt_f = min_a sqrt(h / |a_a|), dt_cv = min_a h / (c0 + visc_max_a) (docs/theory.md section 7)
    const double largest_acc2 = acc2_s[0];
    double dt_f = __longlong_as_double(0x7ff0000000000000LL);  // inf
    if (largest_acc2 > 0.0) dt_f = sqrt(h / sqrt(largest_acc2));
    const double dt_cv = h / (c0 + visc_s[0]);
    double dt_body = __longlong_as_double(0x7ff0000000000000LL);
#if USE_BODIES
    dt_body = body_time_step(n_bodies, mass, inertia, quaternion, force, torque, contact_force,
                             contact_torque, gravity, radius, fixed, h);
#endif
    double smallest = dt_f;
    if (dt_cv < smallest) smallest = dt_cv;
    if (dt_body < smallest) smallest = dt_body;
    double dt = cfl * smallest;
#if USE_LAMINAR_VISCOSITY
    if (viscous_cap < dt) dt = viscous_cap;
#endif
    dt_out[0] = dt;
    // the first step with a fault keeps it, with that step's number: later steps cannot
    // replace it
    if (fault[FAULT_FIRST] == NO_FAULT_KEY && fault[FAULT_PENDING] != NO_FAULT_KEY) {
        fault[FAULT_FIRST] = fault[FAULT_PENDING];
        fault[FAULT_STEP] = fault[FAULT_CALLS];
    }
    fault[FAULT_CALLS] += 1;
}
