"""advect: time integration of the fluid particles and the Monaghan & Kos (1999) time step.

Three second-order integrators (a "step" is one full time step in every speed figure):
- 'verlet', velocity Verlet / kick-drift-kick, one force evaluation per step:
      kick:  v^{n+1/2} = v^n + dt/2 a^n
             rho += dt/2 drho(x^n, v^{n+1/2})      (density stage, table of x^n)
      drift: x^{n+1} = x^n + dt v^{n+1/2}
             rho += dt/2 drho(x^{n+1}, v^{n+1/2})  (density stage, then the pressure)
             a^{n+1} from the force stage
      kick:  v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}
  Density is carried by the continuity rate at the half-step velocity, averaged over the
  positions at both ends: the step is time-reversible and second order. Two simpler forms
  were measured to gain energy without bound in a periodic box (alpha = delta = 0): kicking
  rho with the rates of the two evaluations (first-order drift, growing), and taking the
  pressure from rho half a step behind the positions (unstable).
- 'predictor-corrector' of SPHysics (Monaghan 1989), two evaluations per step:
      predict: phi^{n+1/2} = phi^n + dt/2 F(phi^n)                   (then evaluate at n+1/2)
      correct: phi^{n+1/2} = phi^n + dt/2 F(phi^{n+1/2}); phi^{n+1} = 2 phi^{n+1/2} - phi^n
  with x corrected from the corrected velocity, x^{n+1/2} = x^n + dt/2 v^{n+1/2}.
- 'verlet-dualsphysics', the three-level Verlet of DualSPHysics (Verlet 1967; Dominguez et
  al. 2022), one neighbour pass per step (the density rate and the acceleration together,
  the pressure from rho^n):
      verlet-step:  x^{n+1} = x^n + dt v^n + dt^2/2 a^n
                    v^{n+1} = v^{n-1} + 2 dt a^n,  rho^{n+1} = rho^{n-1} + 2 dt drho^n
      verlet-euler: v^{n+1} = v^n + dt a^n,  rho^{n+1} = rho^n + dt drho^n (x as above),
  the Euler form at the first step and every 40th (scene.VERLET_EULER_EVERY), which keeps
  the odd and the even steps' sequences from drifting apart; v_start and rho_start hold
  v^{n-1} and rho^{n-1}.
Density is integrated only with the continuity method; summation recomputes it.
"""

import math

import numpy as np
from numba import njit, prange

from ..particles import FLUID, WALL

KICK, DRIFT, PREDICT, CORRECT, FORCES_ONLY, VERLET_STEP, VERLET_EULER = 0, 1, 2, 3, 4, 5, 6
NONE_FAR = np.iinfo(np.int64).max  # no particle moved too far (above every index)
PHASES = {
    "kick": KICK,
    "drift": DRIFT,
    "predict": PREDICT,
    "correct": CORRECT,
    "forces_only": FORCES_ONLY,  # sum body forces after an evaluation, move nothing
    "verlet-step": VERLET_STEP,
    "verlet-euler": VERLET_EULER,
}


@njit(cache=True)
def advect(phase, dt, x, v, rho, acc, drho, kind, continuity, damping, shifting, shift, max_move,
           x_start, v_start, rho_start, rank, dbc, rho0):
    """Move fluid particles through one phase of the integrator; returns the lowest original
    index (rank (N,): the particle in each slot, the identity unless the particles were
    reordered) of a fluid particle that moved more than `max_move` [m] (one cell) in this
    phase, or -1. (The lowest index, not the largest move: the GPU's atomicMin gives the same
    one.)

    x, v (N, d), rho (N,) are updated in place; acc (N, d), drho (N,) are the last
    evaluation; `damping` multiplies the velocity after each kick or correction (1: none;
    the settling phase, `damping_time`); with `shifting`, the drift (or the correction)
    also moves each fluid particle by its shift (N, d) from the last density pass;
    x_start, v_start, rho_start hold the step's start
    state (predictor-corrector); v_start, rho_start the previous step's (verlet-dualsphysics).
    With `dbc` (dynamic boundary particles) the verlet-dualsphysics phases also carry the
    walls' densities, which never fall below rho0 [kg/m^3]; the walls do not move. (Under
    velocity Verlet the density stage carries them.)

    Each particle updates only its own entries and the lowest index is a min-reduction, so
    reference/parallel.py compiles this same function with parallel=True; compiled as here
    prange is range.
    """
    dim = x.shape[1]
    half = 0.5 * dt
    max_move2 = max_move * max_move
    if phase == FORCES_ONLY:
        return -1
    far = NONE_FAR
    for a in prange(x.shape[0]):
        if kind[a] != FLUID:
            if dbc and kind[a] == WALL and (phase == VERLET_STEP or phase == VERLET_EULER):
                # no lower than rho0, as the density stage keeps them under velocity Verlet
                if phase == VERLET_EULER:
                    new_rho = rho[a] + dt * drho[a]
                else:
                    new_rho = rho_start[a] + 2.0 * dt * drho[a]
                rho_start[a] = rho[a]
                rho[a] = max(new_rho, rho0)
            continue
        move2 = 0.0
        if phase == KICK:
            for k in range(dim):
                v[a, k] = (v[a, k] + half * acc[a, k]) * damping
        elif phase == DRIFT:
            for k in range(dim):
                step = dt * v[a, k]
                if shifting:
                    step += shift[a, k]
                x[a, k] += step
                move2 += step * step
        elif phase == PREDICT:
            for k in range(dim):
                x_start[a, k] = x[a, k]
                v_start[a, k] = v[a, k]
                step = half * v[a, k]
                x[a, k] += step
                v[a, k] += half * acc[a, k]
                move2 += step * step
            rho_start[a] = rho[a]
            if continuity:
                rho[a] += half * drho[a]
        elif phase == VERLET_STEP or phase == VERLET_EULER:
            for k in range(dim):
                step = dt * v[a, k] + half * dt * acc[a, k]
                x[a, k] += step
                move2 += step * step
                if phase == VERLET_EULER:
                    new_v = v[a, k] + dt * acc[a, k]
                else:
                    new_v = v_start[a, k] + 2.0 * dt * acc[a, k]
                v_start[a, k] = v[a, k]
                v[a, k] = new_v * damping
            if phase == VERLET_EULER:
                new_rho = rho[a] + dt * drho[a]
            else:
                new_rho = rho_start[a] + 2.0 * dt * drho[a]
            rho_start[a] = rho[a]
            rho[a] = new_rho
        else:  # CORRECT
            for k in range(dim):
                v_half = v_start[a, k] + half * acc[a, k]
                x_half = x_start[a, k] + half * v_half
                v[a, k] = (2.0 * v_half - v_start[a, k]) * damping
                new_x = 2.0 * x_half - x_start[a, k]
                if shifting:
                    new_x += shift[a, k]
                # the whole step's move, from x_start: x itself may have been wrapped
                # across a periodic face at the half step, x_start and new_x are not
                step = new_x - x_start[a, k]
                x[a, k] = new_x
                move2 += step * step
            if continuity:
                rho[a] = 2.0 * (rho_start[a] + half * drho[a]) - rho_start[a]
        if move2 > max_move2:
            far = min(far, rank[a])
    return far if far != NONE_FAR else -1


@njit(cache=True)
def fluid_time_step(acc, visc_max, kind, phys):
    """dt = CFL min(dt_f, dt_cv) over fluid particles (Monaghan & Kos 1999; FORMULAS.md 7):
    dt_f = min_a sqrt(h / |a_a|), dt_cv = min_a h / (c0 + visc_max_a). Returns (dt_f, dt_cv)."""
    dim = acc.shape[1]
    largest_acc2 = 0.0
    largest_visc = 0.0
    for a in range(acc.shape[0]):
        if kind[a] != FLUID:
            continue
        a2 = 0.0
        for k in range(dim):
            a2 += acc[a, k] * acc[a, k]
        if a2 > largest_acc2:
            largest_acc2 = a2
        if visc_max[a] > largest_visc:
            largest_visc = visc_max[a]
    dt_f = np.inf
    if largest_acc2 > 0.0:
        dt_f = math.sqrt(phys.h / math.sqrt(largest_acc2))
    dt_cv = phys.h / (phys.c0 + largest_visc)
    return dt_f, dt_cv


def time_step(dt_f: float, dt_cv: float, dt_body: float, phys) -> float:
    """dt = CFL min(dt_f, dt_cv, dt_body), capped by the viscous limit 0.125 h^2 / nu."""
    dt = phys.cfl * min(dt_f, dt_cv, dt_body)
    if phys.use_laminar_viscosity:
        dt = min(dt, 0.125 * phys.h**2 / phys.nu)
    return dt
