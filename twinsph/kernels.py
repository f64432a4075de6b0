"""The smoothing kernels in NumPy, for the host side of every backend and for the checks.

W(r, h) = alpha_d w(q), q = r/h, support 2h (docs/theory.md section 1): the Wendland (1995)
C2 kernel and the cubic spline (Monaghan & Lattanzio 1985), written with the same operations
in the same order as the backends' own (reference/kernels.py in Numba, gpu/sph.cuh in CUDA),
so that a value computed here on the host (W(dx) for the shift, the gauges' interpolation)
is the one the backends compute, and the tests can hold the backends' kernels against it.
Every function takes a scalar or an array of q.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("wendland", "cubic")


def kernel_norm(kernel: str, dim: int, h: float) -> float:
    """alpha_d: 7/(4 pi h^2), 21/(16 pi h^3) (Wendland C2); 10/(7 pi h^2), 1/(pi h^3) (cubic)."""
    if kernel == "wendland":
        if dim == 2:
            return 7.0 / (4.0 * math.pi * h * h)
        return 21.0 / (16.0 * math.pi * h * h * h)
    if dim == 2:
        return 10.0 / (7.0 * math.pi * h * h)
    return 1.0 / (math.pi * h * h * h)


def kernel_w(kernel: str, q, alpha_d: float):
    """W = alpha_d w(q) [1/m^d]; Wendland w = (1 - q/2)^4 (2q + 1), cubic piecewise; 0 from
    q = 2 on."""
    q = np.asarray(q, dtype=np.float64)
    if kernel == "wendland":
        s = 1.0 - 0.5 * q
        w = alpha_d * s * s * s * s * (2.0 * q + 1.0)
    else:
        s = 2.0 - q
        w = np.where(q < 1.0, alpha_d * (1.0 - 1.5 * q * q + 0.75 * q * q * q),
                     alpha_d * 0.25 * s * s * s)
    w = np.where(q < 2.0, w, 0.0)
    return float(w) if w.ndim == 0 else w


def kernel_dwdr(kernel: str, q, alpha_d: float, h: float):
    """dW/dr = alpha_d w'(q) / h [1/m^(d+1)]; Wendland w' = -5 q (1 - q/2)^3."""
    q = np.asarray(q, dtype=np.float64)
    if kernel == "wendland":
        s = 1.0 - 0.5 * q
        dw = alpha_d * (-5.0 * q * s * s * s) / h
    else:
        s = 2.0 - q
        dw = np.where(q < 1.0, alpha_d * (-3.0 * q + 2.25 * q * q) / h,
                      alpha_d * (-0.75 * s * s) / h)
    dw = np.where(q < 2.0, dw, 0.0)
    return float(dw) if dw.ndim == 0 else dw
