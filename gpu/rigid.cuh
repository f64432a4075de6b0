// rigid.cuh: rigid-body kinematics in float64 (reference/body.py), shared by body.cu and
// the body limit of the time step in advect.cu. Bodies are few and their state integrates
// many small increments, so it is float64 in either particle precision (like the clock).
#pragma once

// Hamilton product p q of quaternions (w, x, y, z).
__device__ __forceinline__ void quat_mul(const double p[4], const double q[4], double out[4]) {
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3];
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2];
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1];
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0];
}

// Q(q) with r_lab = Q r_body for a unit quaternion q; out[3 i + j] = Q_ij.
__device__ __forceinline__ void rotation_matrix(const double q[4], double out[9]) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    out[0] = 1.0 - 2.0 * (y * y + z * z);
    out[1] = 2.0 * (x * y - w * z);
    out[2] = 2.0 * (x * z + w * y);
    out[3] = 2.0 * (x * y + w * z);
    out[4] = 1.0 - 2.0 * (x * x + z * z);
    out[5] = 2.0 * (y * z - w * x);
    out[6] = 2.0 * (x * z - w * y);
    out[7] = 2.0 * (y * z + w * x);
    out[8] = 1.0 - 2.0 * (x * x + y * y);
}

// q / |q|, with |q|^2 summed in index order as NumPy's sum of four numbers.
__device__ __forceinline__ void normalise(double q[4]) {
    double s = 0.0;
    for (int i = 0; i < 4; ++i) s += q[i] * q[i];
    const double norm = sqrt(s);
    for (int i = 0; i < 4; ++i) q[i] = q[i] / norm;
}

// q exp(omega dt / 2): q turned by the constant body-frame rate omega over dt.
__device__ __forceinline__ void rotate_by(const double q[4], const double omega[3], double dt,
                                          double out[4]) {
    const double rate = sqrt(omega[0] * omega[0] + omega[1] * omega[1] + omega[2] * omega[2]);
    double turn[4];
    if (rate * dt < 1e-300) {
        turn[0] = 1.0;
        turn[1] = 0.0;
        turn[2] = 0.0;
        turn[3] = 0.0;
    } else {
        const double s = sin(0.5 * rate * dt) / rate;
        turn[0] = cos(0.5 * rate * dt);
        for (int k = 0; k < 3; ++k) turn[k + 1] = s * omega[k];
    }
    quat_mul(q, turn, out);
    normalise(out);
}

// domega/dt = I^-1 (tau_b - omega x (I omega)) in the principal body frame.
__device__ __forceinline__ void euler_rate(const double omega[3], const double inertia[3],
                                           const double torque_body[3], double out[3]) {
    const double iw0 = inertia[0] * omega[0], iw1 = inertia[1] * omega[1],
                 iw2 = inertia[2] * omega[2];
    out[0] = (torque_body[0] - (omega[1] * iw2 - omega[2] * iw1)) / inertia[0];
    out[1] = (torque_body[1] - (omega[2] * iw0 - omega[0] * iw2)) / inertia[1];
    out[2] = (torque_body[2] - (omega[0] * iw1 - omega[1] * iw0)) / inertia[2];
}

// Torque-free rigid rotation of (q, omega) over dt by classical Runge-Kutta substeps
// (|omega| h_sub <= 0.005), in place.
__device__ inline void free_rotation(double q[4], double w[3], const double inertia[3],
                                     double dt) {
    const double zero[3] = {0.0, 0.0, 0.0};
    const double rate = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    int substeps = (int)ceil(rate * dt / 0.005);
    if (substeps < 4) substeps = 4;
    const double h = dt / substeps;
    double pure[4] = {0.0, 0.0, 0.0, 0.0};
    double k1q[4], k2q[4], k3q[4], k4q[4], k1w[3], k2w[3], k3w[3], k4w[3];
    double q2[4], q3[4], q4[4], w2[3], w3[3], w4[3];
    for (int step = 0; step < substeps; ++step) {
        for (int i = 0; i < 3; ++i) pure[i + 1] = w[i];
        quat_mul(q, pure, k1q);
        for (int i = 0; i < 4; ++i) k1q[i] = 0.5 * k1q[i];
        euler_rate(w, inertia, zero, k1w);
        for (int i = 0; i < 3; ++i) w2[i] = w[i] + 0.5 * h * k1w[i];
        for (int i = 0; i < 4; ++i) q2[i] = q[i] + 0.5 * h * k1q[i];
        for (int i = 0; i < 3; ++i) pure[i + 1] = w2[i];
        quat_mul(q2, pure, k2q);
        for (int i = 0; i < 4; ++i) k2q[i] = 0.5 * k2q[i];
        euler_rate(w2, inertia, zero, k2w);
        for (int i = 0; i < 3; ++i) w3[i] = w[i] + 0.5 * h * k2w[i];
        for (int i = 0; i < 4; ++i) q3[i] = q[i] + 0.5 * h * k2q[i];
        for (int i = 0; i < 3; ++i) pure[i + 1] = w3[i];
        quat_mul(q3, pure, k3q);
        for (int i = 0; i < 4; ++i) k3q[i] = 0.5 * k3q[i];
        euler_rate(w3, inertia, zero, k3w);
        for (int i = 0; i < 3; ++i) w4[i] = w[i] + h * k3w[i];
        for (int i = 0; i < 4; ++i) q4[i] = q[i] + h * k3q[i];
        for (int i = 0; i < 3; ++i) pure[i + 1] = w4[i];
        quat_mul(q4, pure, k4q);
        for (int i = 0; i < 4; ++i) k4q[i] = 0.5 * k4q[i];
        euler_rate(w4, inertia, zero, k4w);
        for (int i = 0; i < 4; ++i)
            q[i] = q[i] + h / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
        for (int i = 0; i < 3; ++i)
            w[i] = w[i] + h / 6.0 * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i]);
        normalise(q);
    }
}

// Linear acceleration (F + Fc)/M + g into `lin` and the body-frame torque into
// `torque_body` (2D: the z torque in [2]).
__device__ __forceinline__ void body_acceleration(
    int b, const double* mass, const double* quaternion, const double* force,
    const double* torque, const double* contact_force, const double* contact_torque,
    const double* gravity, double lin[DIM], double torque_body[3]) {
    for (int d = 0; d < DIM; ++d)
        lin[d] = (force[b * DIM + d] + contact_force[b * DIM + d]) / mass[b] + gravity[d];
    double tau[3];
    for (int i = 0; i < 3; ++i) tau[i] = torque[b * 3 + i] + contact_torque[b * 3 + i];
#if DIM == 2
    torque_body[0] = 0.0;
    torque_body[1] = 0.0;
    torque_body[2] = tau[2];
#else
    double rot[9];
    rotation_matrix(&quaternion[b * 4], rot);
    for (int i = 0; i < 3; ++i)
        torque_body[i] = rot[0 * 3 + i] * tau[0] + rot[1 * 3 + i] * tau[1] + rot[2 * 3 + i] * tau[2];
#endif
}

// min over moving bodies of sqrt(h / (|A| + |alpha| r_max)) [s] (inf if none moves).
__device__ inline double body_time_step(
    int n_bodies, const double* mass, const double* inertia, const double* quaternion,
    const double* force, const double* torque, const double* contact_force,
    const double* contact_torque, const double* gravity, const double* radius,
    const int* fixed, double h) {
    double best = __longlong_as_double(0x7ff0000000000000LL);
    double lin[DIM], tau_b[3];
    for (int b = 0; b < n_bodies; ++b) {
        if (fixed[b]) continue;
        body_acceleration(b, mass, quaternion, force, torque, contact_force, contact_torque,
                          gravity, lin, tau_b);
        double s = 0.0;
        for (int d = 0; d < DIM; ++d) s += lin[d] * lin[d];
        const double a_lin = sqrt(s);
        double a_rot = 0.0;
        for (int i = 0; i < 3; ++i) {
            if (inertia[b * 3 + i] > 0.0) {
                const double spin = fabs(tau_b[i]) / inertia[b * 3 + i];
                if (spin > a_rot) a_rot = spin;
            }
        }
        const double total = a_lin + a_rot * radius[b];
        if (total > 0.0) {
            const double limit = sqrt(h / total);
            if (limit < best) best = limit;
        }
    }
    return best;
}
