"""move_body: rigid bodies moved by the summed force and torque of their particles.

Per body (Monaghan, Kos & Issa 2003; docs/theory.md section 12; the poster's last stage):
    M dV/dt = sum_k m_k f_k + M g,     tau = sum_k m_k (r_k - R) x f_k
2D: I dOmega/dt = tau_z, dtheta/dt = Omega.
3D: unit quaternion q (body to lab) and body-frame omega with Euler's equations
    I domega/dt = tau_b - omega x (I omega),  dq/dt = q (0, omega) / 2.
With velocity Verlet the torque enters as half kicks of omega (tau_b = Q^T tau), and the
drift is the torque-free rotation over dt, integrated by classical Runge-Kutta substeps fine enough
that the free motion conserves angular momentum and energy far below the SPH errors.
Body particles, their velocities and their normals then move rigidly with the body.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..particles import BODY
from .advect import DRIFT, FORCES_ONLY, KICK, PREDICT


@njit(cache=True)
def quat_mul(p, q):
    """Hamilton product p q of quaternions (w, x, y, z)."""
    out = np.empty(4)
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    return out


@njit(cache=True)
def rotation_matrix(q):
    """Q(q) with r_lab = Q r_body for a unit quaternion q."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out = np.empty((3, 3))
    out[0, 0] = 1 - 2 * (y * y + z * z)
    out[0, 1] = 2 * (x * y - w * z)
    out[0, 2] = 2 * (x * z + w * y)
    out[1, 0] = 2 * (x * y + w * z)
    out[1, 1] = 1 - 2 * (x * x + z * z)
    out[1, 2] = 2 * (y * z - w * x)
    out[2, 0] = 2 * (x * z - w * y)
    out[2, 1] = 2 * (y * z + w * x)
    out[2, 2] = 1 - 2 * (x * x + y * y)
    return out


@njit(cache=True)
def rotate_by(q, omega, dt):
    """q exp(omega dt / 2): q turned by the constant body-frame rate omega over dt."""
    rate = math.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    turn = np.empty(4)
    if rate * dt < 1e-300:
        turn[0], turn[1], turn[2], turn[3] = 1.0, 0.0, 0.0, 0.0
    else:
        s = math.sin(0.5 * rate * dt) / rate
        turn[0] = math.cos(0.5 * rate * dt)
        for k in range(3):
            turn[k + 1] = s * omega[k]
    out = quat_mul(q, turn)
    return out / math.sqrt(np.sum(out * out))


@njit(cache=True)
def euler_rate(omega, inertia, torque_body):
    """domega/dt = I^-1 (tau_b - omega x (I omega)) in the principal body frame."""
    iw0, iw1, iw2 = inertia[0] * omega[0], inertia[1] * omega[1], inertia[2] * omega[2]
    out = np.empty(3)
    out[0] = (torque_body[0] - (omega[1] * iw2 - omega[2] * iw1)) / inertia[0]
    out[1] = (torque_body[1] - (omega[2] * iw0 - omega[0] * iw2)) / inertia[1]
    out[2] = (torque_body[2] - (omega[0] * iw1 - omega[1] * iw0)) / inertia[2]
    return out


@njit(cache=True)
def free_rotation(q, omega, inertia, dt):
    """Torque-free rigid rotation of (q, omega) over dt by RK4 substeps (|omega| h_sub <= 0.005)."""
    zero = np.zeros(3)
    rate = math.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    substeps = max(4, int(math.ceil(rate * dt / 0.005)))
    h = dt / substeps
    q = q.copy()
    w = omega.copy()
    pure = np.zeros(4)
    for _ in range(substeps):
        pure[1:] = w
        k1q = 0.5 * quat_mul(q, pure)
        k1w = euler_rate(w, inertia, zero)
        w2 = w + 0.5 * h * k1w
        q2 = q + 0.5 * h * k1q
        pure[1:] = w2
        k2q = 0.5 * quat_mul(q2, pure)
        k2w = euler_rate(w2, inertia, zero)
        w3 = w + 0.5 * h * k2w
        q3 = q + 0.5 * h * k2q
        pure[1:] = w3
        k3q = 0.5 * quat_mul(q3, pure)
        k3w = euler_rate(w3, inertia, zero)
        w4 = w + h * k3w
        q4 = q + h * k3q
        pure[1:] = w4
        k4q = 0.5 * quat_mul(q4, pure)
        k4w = euler_rate(w4, inertia, zero)
        q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
        q = q / math.sqrt(np.sum(q * q))
    return q, w


class BodyParticles(NamedTuple):
    """The particle arrays move_body reads and, for body particles, writes (N rows)."""

    x: np.ndarray  # (N, d) positions [m]
    v: np.ndarray  # (N, d) velocities [m/s]
    m: np.ndarray  # (N,) masses [kg]
    acc: np.ndarray  # (N, d) the fluid's reaction on each body particle [m/s^2]
    contact_acc: np.ndarray  # (N, d) walls and other bodies [m/s^2]
    kind: np.ndarray  # (N,)
    body_id: np.ndarray  # (N,)
    normal: np.ndarray  # (N, d) lab-frame surface frame, turned with the body
    tangent1: np.ndarray  # (N, d)
    tangent2: np.ndarray  # (N, d)


class BodyMotion(NamedTuple):
    """Each body's mass properties and motion (twinsph/particles.py Bodies), nb rows."""

    mass: np.ndarray  # (nb,) [kg]
    inertia: np.ndarray  # (nb, 3) principal moments [kg m^2]
    center: np.ndarray  # (nb, d) R [m]
    velocity: np.ndarray  # (nb, d) V [m/s]
    angle: np.ndarray  # (nb,) about z [rad] (2D)
    quaternion: np.ndarray  # (nb, 4) body to lab (3D)
    omega: np.ndarray  # (nb, 3) body-frame angular velocity [rad/s]
    fixed: np.ndarray  # (nb,) bool


class BodyFrames(NamedTuple):
    """Each body particle's place and surface frame in its body's frame (N rows)."""

    offset: np.ndarray  # (N, d) from R [m]
    normal: np.ndarray  # (N, d)
    tangent1: np.ndarray  # (N, d)
    tangent2: np.ndarray  # (N, d)


class BodyLoads(NamedTuple):
    """The summed force and torque on each body (nb rows), lab frame."""

    force: np.ndarray  # (nb, d) from the fluid [N]
    torque: np.ndarray  # (nb, 3) about R [N m]
    contact_force: np.ndarray  # (nb, d) from walls and other bodies [N]
    contact_torque: np.ndarray  # (nb, 3) [N m]


@njit(cache=True)
def body_force_torque(particles, center, loads):
    """Sum m_k f_k and m_k (r_k - R) x f_k over each body's particles, in index order."""
    x, m, acc, contact_acc = particles.x, particles.m, particles.acc, particles.contact_acc
    force, torque = loads.force, loads.torque
    contact_force, contact_torque = loads.contact_force, loads.contact_torque
    dim = x.shape[1]
    force[:] = 0.0
    torque[:] = 0.0
    contact_force[:] = 0.0
    contact_torque[:] = 0.0
    arm = np.zeros(3)
    f = np.zeros(3)
    g = np.zeros(3)
    for k in range(x.shape[0]):
        if particles.kind[k] != BODY:
            continue
        b = particles.body_id[k]
        for d in range(dim):
            arm[d] = x[k, d] - center[b, d]
            f[d] = m[k] * acc[k, d]
            g[d] = m[k] * contact_acc[k, d]
            force[b, d] += f[d]
            contact_force[b, d] += g[d]
        torque[b, 0] += arm[1] * f[2] - arm[2] * f[1]
        torque[b, 1] += arm[2] * f[0] - arm[0] * f[2]
        torque[b, 2] += arm[0] * f[1] - arm[1] * f[0]
        contact_torque[b, 0] += arm[1] * g[2] - arm[2] * g[1]
        contact_torque[b, 1] += arm[2] * g[0] - arm[0] * g[2]
        contact_torque[b, 2] += arm[0] * g[1] - arm[1] * g[0]


@njit(cache=True)
def body_acceleration(b, motion, loads, gravity, lin, torque_body):
    """Linear acceleration (F + Fc)/M + g into `lin` and the body-frame torque into
    `torque_body` (2D: the z torque in [2])."""
    dim = lin.shape[0]
    for d in range(dim):
        lin[d] = (loads.force[b, d] + loads.contact_force[b, d]) / motion.mass[b] + gravity[d]
    tau = loads.torque[b] + loads.contact_torque[b]
    if dim == 2:
        torque_body[:] = 0.0
        torque_body[2] = tau[2]
    else:
        rot = rotation_matrix(motion.quaternion[b])
        for i in range(3):
            torque_body[i] = rot[0, i] * tau[0] + rot[1, i] * tau[1] + rot[2, i] * tau[2]


# ------------------------------------------------------------------ one phase, one body


@njit(cache=True)
def body_kick(b, dt, motion, lin, tau_b):
    """V += dt/2 A, omega += dt/2 I^-1 tau_b (the Euler term is in the drift)."""
    half = 0.5 * dt
    for d in range(lin.shape[0]):
        motion.velocity[b, d] += half * lin[d]
    if lin.shape[0] == 2:
        motion.omega[b, 2] += half * tau_b[2] / motion.inertia[b, 2]
    else:
        for i in range(3):
            motion.omega[b, i] += half * tau_b[i] / motion.inertia[b, i]


@njit(cache=True)
def body_drift(b, dt, motion, dim):
    """R += dt V; the orientation by the torque-free rotation over dt."""
    for d in range(dim):
        motion.center[b, d] += dt * motion.velocity[b, d]
    if dim == 2:
        motion.angle[b] += dt * motion.omega[b, 2]
    else:
        q_new, w_new = free_rotation(motion.quaternion[b], motion.omega[b], motion.inertia[b],
                                     dt)
        motion.quaternion[b] = q_new
        motion.omega[b] = w_new


@njit(cache=True)
def body_predict(b, dt, motion, start, lin, tau_b):
    """phi^{n+1/2} = phi^n + dt/2 F(phi^n), phi^n kept in `start`."""
    half = 0.5 * dt
    center_start, velocity_start, angle_start, quaternion_start, omega_start = start
    center_start[b] = motion.center[b]
    velocity_start[b] = motion.velocity[b]
    angle_start[b] = motion.angle[b]
    quaternion_start[b] = motion.quaternion[b]
    omega_start[b] = motion.omega[b]
    for d in range(lin.shape[0]):
        motion.center[b, d] += half * motion.velocity[b, d]
        motion.velocity[b, d] += half * lin[d]
    if lin.shape[0] == 2:
        motion.angle[b] += half * motion.omega[b, 2]
        motion.omega[b, 2] += half * tau_b[2] / motion.inertia[b, 2]
    else:
        rate = euler_rate(motion.omega[b], motion.inertia[b], tau_b)
        motion.quaternion[b] = rotate_by(motion.quaternion[b], motion.omega[b], half)
        motion.omega[b] = motion.omega[b] + half * rate


@njit(cache=True)
def body_correct(b, dt, motion, start, lin, tau_b):
    """phi^{n+1/2} = phi^n + dt/2 F(phi^{n+1/2}), phi^{n+1} = 2 phi^{n+1/2} - phi^n."""
    center_start, velocity_start, angle_start, quaternion_start, omega_start = start
    half = 0.5 * dt
    for d in range(lin.shape[0]):
        v_half = velocity_start[b, d] + half * lin[d]
        motion.center[b, d] = center_start[b, d] + dt * v_half
        motion.velocity[b, d] = 2.0 * v_half - velocity_start[b, d]
    if lin.shape[0] == 2:
        w_half = omega_start[b, 2] + half * tau_b[2] / motion.inertia[b, 2]
        motion.angle[b] = angle_start[b] + dt * w_half
        motion.omega[b, 2] = 2.0 * w_half - omega_start[b, 2]
    else:
        rate = euler_rate(motion.omega[b], motion.inertia[b], tau_b)
        w_half = omega_start[b] + half * rate
        motion.quaternion[b] = rotate_by(quaternion_start[b], w_half, dt)
        motion.omega[b] = 2.0 * w_half - omega_start[b]


@njit(cache=True)
def move_body(phase, dt, particles, motion, frames, loads, gravity, start):
    """One integrator phase of every body, then its particles placed rigidly.

    particles, motion, frames, loads: the NamedTuples above; gravity (d,) [m/s^2]; start,
    the predictor-corrector's step start (centre, velocity, angle, quaternion, omega).
    Forces are summed in every phase but the drift (the particles' accelerations are those
    of the last evaluation). Body state arrays are updated in place.
    """
    dim = particles.x.shape[1]
    if phase != DRIFT:
        body_force_torque(particles, motion.center, loads)
    if phase == FORCES_ONLY:
        return
    lin = np.zeros(dim)
    tau_b = np.zeros(3)
    for b in range(motion.mass.shape[0]):
        if motion.fixed[b]:
            continue
        body_acceleration(b, motion, loads, gravity, lin, tau_b)
        if phase == KICK:
            body_kick(b, dt, motion, lin, tau_b)
        elif phase == DRIFT:
            body_drift(b, dt, motion, dim)
        elif phase == PREDICT:
            body_predict(b, dt, motion, start, lin, tau_b)
        else:  # CORRECT
            body_correct(b, dt, motion, start, lin, tau_b)
    place_body_particles(particles, motion, frames)


@njit(cache=True)
def body_rotations(motion, dim):
    """(nb, 3, 3) Q of every body: the 2D rotation by its angle, or Q(q) in 3D."""
    nb = motion.center.shape[0]
    rots = np.zeros((nb, 3, 3))
    for b in range(nb):
        if dim == 2:
            c, s = math.cos(motion.angle[b]), math.sin(motion.angle[b])
            rots[b, 0, 0], rots[b, 0, 1], rots[b, 1, 0], rots[b, 1, 1] = c, -s, s, c
            rots[b, 2, 2] = 1.0
        else:
            rots[b] = rotation_matrix(motion.quaternion[b])
    return rots


@njit(cache=True)
def place_body_particles(particles, motion, frames):
    """r_k = R + Q offset_k, v_k = V + omega x (r_k - R), frame vectors rotated by Q."""
    x, v, omega = particles.x, particles.v, motion.omega
    dim = x.shape[1]
    rots = body_rotations(motion, dim)
    arm = np.zeros(3)
    w_lab = np.zeros(3)
    for k in range(x.shape[0]):
        if particles.kind[k] != BODY:
            continue
        b = particles.body_id[k]
        rot = rots[b]
        for i in range(3):
            w_lab[i] = rot[i, 0] * omega[b, 0] + rot[i, 1] * omega[b, 1] + rot[i, 2] * omega[b, 2]
        if dim == 2:
            w_lab[0] = 0.0
            w_lab[1] = 0.0
            w_lab[2] = omega[b, 2]
        arm[:] = 0.0
        for i in range(dim):
            s_x = 0.0
            s_n = 0.0
            s_t1 = 0.0
            s_t2 = 0.0
            for j in range(dim):
                s_x += rot[i, j] * frames.offset[k, j]
                s_n += rot[i, j] * frames.normal[k, j]
                s_t1 += rot[i, j] * frames.tangent1[k, j]
                s_t2 += rot[i, j] * frames.tangent2[k, j]
            arm[i] = s_x
            x[k, i] = motion.center[b, i] + s_x
            particles.normal[k, i] = s_n
            particles.tangent1[k, i] = s_t1
            particles.tangent2[k, i] = s_t2
        spin = np.empty(3)
        spin[0] = w_lab[1] * arm[2] - w_lab[2] * arm[1]
        spin[1] = w_lab[2] * arm[0] - w_lab[0] * arm[2]
        spin[2] = w_lab[0] * arm[1] - w_lab[1] * arm[0]
        for i in range(dim):
            v[k, i] = motion.velocity[b, i] + spin[i]


@njit(cache=True)
def body_time_step(motion, loads, gravity, radius, h):
    """min over moving bodies of sqrt(h / (|A| + |alpha| r_max)) [s] (inf if none moves)."""
    dim = gravity.shape[0]
    lin = np.zeros(dim)
    tau_b = np.zeros(3)
    best = np.inf
    for b in range(motion.mass.shape[0]):
        if motion.fixed[b]:
            continue
        body_acceleration(b, motion, loads, gravity, lin, tau_b)
        a_lin = math.sqrt(np.sum(lin * lin))
        a_rot = 0.0
        for i in range(3):
            if motion.inertia[b, i] > 0.0:
                a_rot = max(a_rot, abs(tau_b[i]) / motion.inertia[b, i])
        total = a_lin + a_rot * radius[b]
        if total > 0.0:
            best = min(best, math.sqrt(h / total))
    return best
