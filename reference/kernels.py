"""Smoothing kernels W(r, h) = alpha_d w(q), q = r/h, support 2h (docs/theory.md section 1).

Kernel ids: `WENDLAND` = Wendland (1995) C2, `CUBIC` = cubic spline (Monaghan & Lattanzio
1985). `kernel_w` returns W [1/m^d]; `kernel_dwdr` returns dW/dr [1/m^(d+1)], so that
grad_a W_ab = dW/dr * r_ab / r.
"""

import math

from numba import njit

WENDLAND, CUBIC = 0, 1
KERNEL_IDS = {"wendland": WENDLAND, "cubic": CUBIC}


@njit(cache=True)
def kernel_norm(kernel_id, dim, h):
    """alpha_d: 7/(4 pi h^2), 21/(16 pi h^3) (Wendland C2); 10/(7 pi h^2), 1/(pi h^3) (cubic)."""
    if kernel_id == WENDLAND:
        if dim == 2:
            return 7.0 / (4.0 * math.pi * h * h)
        return 21.0 / (16.0 * math.pi * h * h * h)
    if dim == 2:
        return 10.0 / (7.0 * math.pi * h * h)
    return 1.0 / (math.pi * h * h * h)


@njit(cache=True, inline="always")
def kernel_w(kernel_id, q, alpha_d):
    """W = alpha_d w(q); Wendland w = (1 - q/2)^4 (2q + 1); cubic piecewise in q."""
    if q >= 2.0:
        return 0.0
    if kernel_id == WENDLAND:
        s = 1.0 - 0.5 * q
        return alpha_d * s * s * s * s * (2.0 * q + 1.0)
    if q < 1.0:
        return alpha_d * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    s = 2.0 - q
    return alpha_d * 0.25 * s * s * s


@njit(cache=True, inline="always")
def kernel_dwdr(kernel_id, q, alpha_d, h):
    """dW/dr = alpha_d w'(q) / h; Wendland w' = -5 q (1 - q/2)^3."""
    if q >= 2.0:
        return 0.0
    if kernel_id == WENDLAND:
        s = 1.0 - 0.5 * q
        return alpha_d * (-5.0 * q * s * s * s) / h
    if q < 1.0:
        return alpha_d * (-3.0 * q + 2.25 * q * q) / h
    s = 2.0 - q
    return alpha_d * (-0.75 * s * s) / h


@njit(cache=True, inline="always")
def gradient_factor(kernel_id, r, inv_h, grad_norm):
    """f = (dW/dr) / r, so that grad_a W_ab = f r_ab; inv_h = 1/h, grad_norm = alpha_d/h^2.

    With q = r/h, f = alpha_d w'(q) / (h r) = (alpha_d/h^2) w'(q)/q, and w'(q)/q has no 1/q
    where the kernel is a polynomial: Wendland -5 (1 - q/2)^3, cubic -3 + 2.25 q (q < 1),
    -0.75 (2 - q)^2 / q (1 <= q < 2). So every pair pays one multiplication for q instead of
    the three divisions of kernel_dwdr(r/h)/r, which stood one after the other on the pair's
    critical path (docs/decisions.md, *The kernel gradient without divisions*). f is finite
    at r = 0, where r_ab = 0: a coincident pair adds no gradient."""
    q = r * inv_h
    if q >= 2.0:
        return 0.0
    if kernel_id == WENDLAND:
        s = 1.0 - 0.5 * q
        return grad_norm * (-5.0 * s * s * s)
    if q < 1.0:
        return grad_norm * (-3.0 + 2.25 * q)
    s = 2.0 - q
    return grad_norm * (-0.75 * s * s / q)
