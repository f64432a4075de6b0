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
from typing import NamedTuple

import numpy as np
from numba import njit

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


class Motion(NamedTuple):
    """What advect moves and what moves it, a row per particle (SI units)."""

    x: np.ndarray  # (N, d) positions, updated
    v: np.ndarray  # (N, d) velocities, updated
    rho: np.ndarray  # (N,) densities, updated (continuity)
    acc: np.ndarray  # (N, d) the last evaluation's accelerations
    drho: np.ndarray  # (N,) the last evaluation's continuity rates
    shift: np.ndarray  # (N, d) the particle shift of the last density pass (shifting)
    kind: np.ndarray  # (N,)


class StepStart(NamedTuple):
    """The state a phase starts from: the step's start (predictor-corrector) or the
    previous step's v^{n-1}, rho^{n-1} (verlet-dualsphysics)."""

    x: np.ndarray  # (N, d)
    v: np.ndarray  # (N, d)
    rho: np.ndarray  # (N,)


# ------------------------------------------------------------------ one phase, one particle
# Each returns the square of the particle's move [m^2] (0 where the phase moves nothing).


@njit(cache=True, inline="always")
def kick(a, dt, damping, motion):
    """v += dt/2 a, times the settling damping."""
    v, acc = motion.v, motion.acc
    for k in range(v.shape[1]):
        v[a, k] = (v[a, k] + 0.5 * dt * acc[a, k]) * damping
    return 0.0


@njit(cache=True, inline="always")
def drift(a, dt, motion, phys):
    """x += dt v, plus the particle shift with shifting."""
    x, v = motion.x, motion.v
    move2 = 0.0
    for k in range(x.shape[1]):
        step = dt * v[a, k]
        if phys.use_shifting:
            step += motion.shift[a, k]
        x[a, k] += step
        move2 += step * step
    return move2


@njit(cache=True, inline="always")
def predict(a, dt, motion, start, phys):
    """phi^{n+1/2} = phi^n + dt/2 F(phi^n), phi^n kept in `start`."""
    x, v, acc = motion.x, motion.v, motion.acc
    half = 0.5 * dt
    move2 = 0.0
    for k in range(x.shape[1]):
        start.x[a, k] = x[a, k]
        start.v[a, k] = v[a, k]
        step = half * v[a, k]
        x[a, k] += step
        v[a, k] += half * acc[a, k]
        move2 += step * step
    start.rho[a] = motion.rho[a]
    if not phys.summation:
        motion.rho[a] += half * motion.drho[a]
    return move2


@njit(cache=True, inline="always")
def correct(a, dt, damping, motion, start, phys):
    """phi^{n+1/2} = phi^n + dt/2 F(phi^{n+1/2}), phi^{n+1} = 2 phi^{n+1/2} - phi^n, x from
    the corrected velocity; plus the particle shift with shifting."""
    x, v, acc = motion.x, motion.v, motion.acc
    half = 0.5 * dt
    move2 = 0.0
    for k in range(x.shape[1]):
        v_half = start.v[a, k] + half * acc[a, k]
        x_half = start.x[a, k] + half * v_half
        v[a, k] = (2.0 * v_half - start.v[a, k]) * damping
        new_x = 2.0 * x_half - start.x[a, k]
        if phys.use_shifting:
            new_x += motion.shift[a, k]
        # the whole step's move, from the start: x itself may have been wrapped across a
        # periodic face at the half step, the start and new_x are not
        step = new_x - start.x[a, k]
        x[a, k] = new_x
        move2 += step * step
    if not phys.summation:
        motion.rho[a] = 2.0 * (start.rho[a] + half * motion.drho[a]) - start.rho[a]
    return move2


@njit(cache=True, inline="always")
def verlet_step(a, dt, damping, euler, motion, start):
    """x^{n+1} = x^n + dt v^n + dt^2/2 a^n; v^{n+1} = v^{n-1} + 2 dt a^n and rho^{n+1} =
    rho^{n-1} + 2 dt drho^n, or with `euler` v^n + dt a^n and rho^n + dt drho^n."""
    x, v, acc, rho = motion.x, motion.v, motion.acc, motion.rho
    move2 = 0.0
    for k in range(x.shape[1]):
        step = dt * v[a, k] + 0.5 * dt * dt * acc[a, k]
        x[a, k] += step
        move2 += step * step
        if euler:
            new_v = v[a, k] + dt * acc[a, k]
        else:
            new_v = start.v[a, k] + 2.0 * dt * acc[a, k]
        start.v[a, k] = v[a, k]
        v[a, k] = new_v * damping
    if euler:
        new_rho = rho[a] + dt * motion.drho[a]
    else:
        new_rho = start.rho[a] + 2.0 * dt * motion.drho[a]
    start.rho[a] = rho[a]
    rho[a] = new_rho
    return move2


@njit(cache=True, inline="always")
def verlet_wall_density(a, dt, euler, motion, start, phys):
    """A dynamic boundary particle's density through a verlet-dualsphysics step, no lower
    than rho0, as the density stage keeps it under velocity Verlet; walls do not move."""
    if euler:
        new_rho = motion.rho[a] + dt * motion.drho[a]
    else:
        new_rho = start.rho[a] + 2.0 * dt * motion.drho[a]
    start.rho[a] = motion.rho[a]
    motion.rho[a] = max(new_rho, phys.rho0)
    return 0.0


@njit(cache=True)
def advect_particle(a, phase, dt, damping, motion, start, phys):
    """Particle a through one phase of the integrator; returns the square of its move."""
    euler = phase == VERLET_EULER
    if motion.kind[a] != FLUID:
        if phys.dbc and motion.kind[a] == WALL and (phase == VERLET_STEP or euler):
            return verlet_wall_density(a, dt, euler, motion, start, phys)
        return 0.0
    if phase == KICK:
        return kick(a, dt, damping, motion)
    if phase == DRIFT:
        return drift(a, dt, motion, phys)
    if phase == PREDICT:
        return predict(a, dt, motion, start, phys)
    if phase == VERLET_STEP or euler:
        return verlet_step(a, dt, damping, euler, motion, start)
    return correct(a, dt, damping, motion, start, phys)


@njit(cache=True)
def advect(phase, dt, damping, max_move, motion: Motion, start: StepStart, rank, phys):
    """Move the fluid particles through one phase of the integrator (PHASES); returns the
    lowest original index (rank (N,): the particle in each slot, the identity unless the
    particles were reordered) of a fluid particle that moved more than `max_move` [m] (one
    cell) in this phase, or -1. (The lowest index, not the largest move: the GPU's
    atomicMin gives the same one.)

    `damping` multiplies the velocity after each kick or correction (1: none; the settling
    phase, `damping_time`). With phys.dbc (dynamic boundary particles) the
    verlet-dualsphysics phases also carry the walls' densities; under velocity Verlet the
    density stage carries them.
    """
    if phase == FORCES_ONLY:
        return -1
    max_move2 = max_move * max_move
    far = NONE_FAR
    for a in range(motion.x.shape[0]):
        if advect_particle(a, phase, dt, damping, motion, start, phys) > max_move2:
            far = min(far, rank[a])
    return far if far != NONE_FAR else -1


@njit(cache=True)
def fluid_time_step(acc, visc_max, kind, phys):
    """dt = CFL min(dt_f, dt_cv) over fluid particles (Monaghan & Kos 1999; docs/theory.md
    section 7):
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
