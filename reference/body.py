"""move_body: rigid bodies moved by the summed force and torque of their particles.

Per body (Monaghan, Kos & Issa 2003; FORMULAS.md 12; the poster's last stage):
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


@njit(cache=True)
def body_force_torque(x, m, acc, contact_acc, kind, body_id, center, force, torque,
                      contact_force, contact_torque):
    """Sum m_k f_k and m_k (r_k - R) x f_k over each body's particles, in index order."""
    dim = x.shape[1]
    force[:] = 0.0
    torque[:] = 0.0
    contact_force[:] = 0.0
    contact_torque[:] = 0.0
    arm = np.zeros(3)
    f = np.zeros(3)
    g = np.zeros(3)
    for k in range(x.shape[0]):
        if kind[k] != BODY:
            continue
        b = body_id[k]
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
def body_acceleration(b, mass, inertia, quaternion, force, torque, contact_force,
                      contact_torque, gravity, lin, torque_body):
    """Linear acceleration (F + Fc)/M + g into `lin` and the body-frame torque into
    `torque_body` (2D: the z torque in [2])."""
    dim = lin.shape[0]
    for d in range(dim):
        lin[d] = (force[b, d] + contact_force[b, d]) / mass[b] + gravity[d]
    tau = torque[b] + contact_torque[b]
    if dim == 2:
        torque_body[:] = 0.0
        torque_body[2] = tau[2]
    else:
        rot = rotation_matrix(quaternion[b])
        for i in range(3):
            torque_body[i] = rot[0, i] * tau[0] + rot[1, i] * tau[1] + rot[2, i] * tau[2]


@njit(cache=True)
def move_body(
    phase, dt, x, v, m, acc, contact_acc, kind, body_id, normal, tangent1, tangent2,
    mass, inertia, center, velocity, angle, quaternion, omega, fixed,
    offset, offset_normal, offset_tangent1, offset_tangent2,
    force, torque, contact_force, contact_torque, gravity,
    center_start, velocity_start, angle_start, quaternion_start, omega_start,
):
    """One integrator phase of every body, then its particles placed rigidly.

    Forces are summed in every phase but the drift (the particles' accelerations are those
    of the last evaluation). Body state arrays are updated in place.
    """
    dim = x.shape[1]
    nb = mass.shape[0]
    if phase != DRIFT:
        body_force_torque(x, m, acc, contact_acc, kind, body_id, center, force, torque,
                          contact_force, contact_torque)
    if phase == FORCES_ONLY:
        return
    lin = np.zeros(dim)
    tau_b = np.zeros(3)
    half = 0.5 * dt
    for b in range(nb):
        if fixed[b]:
            continue
        body_acceleration(b, mass, inertia, quaternion, force, torque, contact_force,
                          contact_torque, gravity, lin, tau_b)
        if phase == KICK:
            for d in range(dim):
                velocity[b, d] += half * lin[d]
            if dim == 2:
                omega[b, 2] += half * tau_b[2] / inertia[b, 2]
            else:
                for i in range(3):
                    omega[b, i] += half * tau_b[i] / inertia[b, i]
        elif phase == DRIFT:
            for d in range(dim):
                center[b, d] += dt * velocity[b, d]
            if dim == 2:
                angle[b] += dt * omega[b, 2]
            else:
                q_new, w_new = free_rotation(quaternion[b], omega[b], inertia[b], dt)
                quaternion[b] = q_new
                omega[b] = w_new
        elif phase == PREDICT:
            center_start[b] = center[b]
            velocity_start[b] = velocity[b]
            angle_start[b] = angle[b]
            quaternion_start[b] = quaternion[b]
            omega_start[b] = omega[b]
            for d in range(dim):
                center[b, d] += half * velocity[b, d]
                velocity[b, d] += half * lin[d]
            if dim == 2:
                angle[b] += half * omega[b, 2]
                omega[b, 2] += half * tau_b[2] / inertia[b, 2]
            else:
                rate = euler_rate(omega[b], inertia[b], tau_b)
                quaternion[b] = rotate_by(quaternion[b], omega[b], half)
                omega[b] = omega[b] + half * rate
        else:  # CORRECT
            for d in range(dim):
                v_half = velocity_start[b, d] + half * lin[d]
                center[b, d] = center_start[b, d] + dt * v_half
                velocity[b, d] = 2.0 * v_half - velocity_start[b, d]
            if dim == 2:
                w_half = omega_start[b, 2] + half * tau_b[2] / inertia[b, 2]
                angle[b] = angle_start[b] + dt * w_half
                omega[b, 2] = 2.0 * w_half - omega_start[b, 2]
            else:
                rate = euler_rate(omega[b], inertia[b], tau_b)
                w_half = omega_start[b] + half * rate
                quaternion[b] = rotate_by(quaternion_start[b], w_half, dt)
                omega[b] = 2.0 * w_half - omega_start[b]
    place_body_particles(x, v, kind, body_id, normal, tangent1, tangent2, center, velocity,
                         angle, quaternion, omega, offset, offset_normal, offset_tangent1,
                         offset_tangent2)


@njit(cache=True)
def place_body_particles(x, v, kind, body_id, normal, tangent1, tangent2, center, velocity,
                         angle, quaternion, omega, offset, offset_normal, offset_tangent1,
                         offset_tangent2):
    """r_k = R + Q offset_k, v_k = V + omega x (r_k - R), frame vectors rotated by Q."""
    dim = x.shape[1]
    nb = center.shape[0]
    rots = np.zeros((nb, 3, 3))
    for b in range(nb):
        if dim == 2:
            c, s = math.cos(angle[b]), math.sin(angle[b])
            rots[b, 0, 0], rots[b, 0, 1], rots[b, 1, 0], rots[b, 1, 1] = c, -s, s, c
            rots[b, 2, 2] = 1.0
        else:
            rots[b] = rotation_matrix(quaternion[b])
    arm = np.zeros(3)
    w_lab = np.zeros(3)
    for k in range(x.shape[0]):
        if kind[k] != BODY:
            continue
        b = body_id[k]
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
                s_x += rot[i, j] * offset[k, j]
                s_n += rot[i, j] * offset_normal[k, j]
                s_t1 += rot[i, j] * offset_tangent1[k, j]
                s_t2 += rot[i, j] * offset_tangent2[k, j]
            arm[i] = s_x
            x[k, i] = center[b, i] + s_x
            normal[k, i] = s_n
            tangent1[k, i] = s_t1
            tangent2[k, i] = s_t2
        spin = np.empty(3)
        spin[0] = w_lab[1] * arm[2] - w_lab[2] * arm[1]
        spin[1] = w_lab[2] * arm[0] - w_lab[0] * arm[2]
        spin[2] = w_lab[0] * arm[1] - w_lab[1] * arm[0]
        for i in range(dim):
            v[k, i] = velocity[b, i] + spin[i]


@njit(cache=True)
def body_time_step(mass, inertia, quaternion, force, torque, contact_force, contact_torque,
                   gravity, radius, fixed, h):
    """min over moving bodies of sqrt(h / (|A| + |alpha| r_max)) [s] (inf if none moves)."""
    dim = gravity.shape[0]
    lin = np.zeros(dim)
    tau_b = np.zeros(3)
    best = np.inf
    for b in range(mass.shape[0]):
        if fixed[b]:
            continue
        body_acceleration(b, mass, inertia, quaternion, force, torque, contact_force,
                          contact_torque, gravity, lin, tau_b)
        a_lin = math.sqrt(np.sum(lin * lin))
        a_rot = 0.0
        for i in range(3):
            if inertia[b, i] > 0.0:
                a_rot = max(a_rot, abs(tau_b[i]) / inertia[b, i])
        total = a_lin + a_rot * radius[b]
        if total > 0.0:
            best = min(best, math.sqrt(h / total))
    return best
