"""advect and the time step on the device (kernels in advect.cu; reference/advect.py).

Velocity Verlet (kick-drift-kick), the SPHysics predictor-corrector (Monaghan 1989) or the
three-level Verlet of DualSPHysics for the fluid, and dt = CFL min(dt_f, dt_cv, dt_body) of
Monaghan & Kos (1999), capped by 0.125 h^2 / nu with laminar viscosity, reduced and computed
on the device: the next step starts without the host seeing dt.
"""

from __future__ import annotations

import numpy as np

from .table import THREADS, blocks_for

KICK, DRIFT, PREDICT, CORRECT, FORCES_ONLY, VERLET_STEP, VERLET_EULER = 0, 1, 2, 3, 4, 5, 6
PHASES = {"kick": KICK, "drift": DRIFT, "predict": PREDICT, "correct": CORRECT,
          "forces_only": FORCES_ONLY, "verlet-step": VERLET_STEP, "verlet-euler": VERLET_EULER}
REDUCE_THREADS = 256  # advect.cu REDUCE_THREADS
MAX_REDUCE_BLOCKS = 1024  # advect.cu MAX_REDUCE_BLOCKS


def advect(kernels, state, phase: int, dt, clock, damping_time: float, largest_move: float,
           fault, rho0: float) -> None:
    """One integrator phase of the fluid (and, with dynamic boundary particles under the
    three-level Verlet, of the walls' densities, no lower than rho0 [kg/m^3]); dt and clock
    are () float64 device arrays."""
    if phase == FORCES_ONLY:
        return
    n = state.n
    kernels.advect((blocks_for(n),), (THREADS,), (
        np.int32(phase), dt, clock, np.float64(damping_time), state.x, state.v, state.rho,
        state.acc, state.drho, state.optional("shift"), state.kind, state.original_id,
        state.optional("x_start"), state.optional("v_start"), state.optional("rho_start"),
        np.float64(largest_move), state.real(rho0), fault, np.int32(n)))


def time_step(kernels, state, params, rigid, block_acc2, block_visc, fault):
    """The next dt as a new () float64 device array (fluid and body limits)."""
    import cupy

    n = state.n
    n_blocks = min(MAX_REDUCE_BLOCKS, blocks_for(n, REDUCE_THREADS))
    kernels.fluid_time_step((n_blocks,), (REDUCE_THREADS,), (
        state.acc, state.visc_max, state.kind, block_acc2, block_visc, np.int32(n)))
    viscous_cap = 0.125 * params.h**2 / params.nu if params.nu > 0 else np.inf
    dt = cupy.empty((), cupy.float64)
    args = [block_acc2, block_visc, np.int32(n_blocks), np.float64(params.h),
            np.float64(params.c0), np.float64(params.cfl), np.float64(viscous_cap)]
    if rigid is not None:
        args += [np.int32(rigid.n), rigid.mass, rigid.inertia, rigid.quaternion, rigid.force,
                 rigid.torque, rigid.contact_force, rigid.contact_torque, rigid.gravity,
                 rigid.radius, rigid.fixed]
    args += [dt, fault]
    kernels.time_step((1,), (MAX_REDUCE_BLOCKS,), tuple(args))
    return dt
