"""Both smoothing kernels are normalised, have support 2h, and dW/dr is the derivative of W."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twinsph.reference.kernels import (
    CUBIC,
    WENDLAND,
    gradient_factor,
    kernel_dwdr,
    kernel_norm,
    kernel_w,
)

KERNELS = [pytest.param(WENDLAND, id="wendland"), pytest.param(CUBIC, id="cubic")]


def _w(kernel_id, r, h, dim):
    alpha_d = kernel_norm(kernel_id, dim, h)
    return np.array([kernel_w(kernel_id, float(ri) / h, alpha_d) for ri in np.ravel(r)])


def _dwdr(kernel_id, r, h, dim):
    alpha_d = kernel_norm(kernel_id, dim, h)
    return np.array([kernel_dwdr(kernel_id, float(ri) / h, alpha_d, h) for ri in np.ravel(r)])


def _simpson(y, dx):
    """Composite Simpson's rule on an odd number of equally spaced samples."""
    assert len(y) % 2 == 1
    return dx / 3.0 * (y[0] + y[-1] + 4.0 * y[1:-1:2].sum() + 2.0 * y[2:-1:2].sum())


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("h", [0.013, 1.0, 2.5])
def test_kernel_integrates_to_one_radially(kernel_id, dim, h):
    # int W dV = int_0^2h W(r) S_d r^(d-1) dr, S_2 = 2 pi, S_3 = 4 pi; the grid has a node
    # at r = h (the cubic spline's knot) and runs past 2h to catch any tail
    intervals = 4000
    r = np.linspace(0.0, 3.0 * h, 3 * intervals // 2 + 1)
    shell = 2.0 * math.pi * r if dim == 2 else 4.0 * math.pi * r * r
    total = _simpson(_w(kernel_id, r, h, dim) * shell, r[1] - r[0])
    assert total == pytest.approx(1.0, rel=1e-9, abs=0.0)


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_sum_over_a_cartesian_lattice_is_one(kernel_id, dim):
    # sum_b W(r_ab) dx^d over a lattice of spacing dx = h/8 around a point off the lattice
    h = 0.04
    dx = h / 8.0
    offsets = np.arange(-17, 18) * dx
    grids = np.meshgrid(*[offsets] * dim, indexing="ij")
    point = np.array([0.3, 0.17, 0.41][:dim]) * dx
    r = np.sqrt(sum((g - p) ** 2 for g, p in zip(grids, point, strict=True))).ravel()
    total = _w(kernel_id, r, h, dim).sum() * dx**dim
    assert total == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_and_its_derivative_vanish_at_and_beyond_q_2(kernel_id, dim):
    h = 0.03
    alpha_d = kernel_norm(kernel_id, dim, h)
    for q in (2.0, 2.0 + 1e-12, 2.5, 3.0, 17.0):
        assert kernel_w(kernel_id, q, alpha_d) == 0.0
        assert kernel_dwdr(kernel_id, q, alpha_d, h) == 0.0
    # and is positive, decreasing and continuous up to the edge
    q_inside = np.linspace(0.0, 2.0 - 1e-9, 500)
    w = np.array([kernel_w(kernel_id, q, alpha_d) for q in q_inside])
    assert np.all(w > 0.0)
    assert np.all(np.diff(w) < 0.0)
    assert kernel_w(kernel_id, 2.0 - 1e-6, alpha_d) < 1e-12 * alpha_d


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_dwdr_matches_central_difference_of_w(kernel_id, dim):
    h = 0.021
    q = np.linspace(0.05, 1.95, 191)
    r = q * h
    step = 1e-5 * h
    fd = (_w(kernel_id, r + step, h, dim) - _w(kernel_id, r - step, h, dim)) / (2.0 * step)
    exact = _dwdr(kernel_id, r, h, dim)
    assert np.all(exact < 0.0)
    np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=0.0)


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_dwdr_is_zero_at_the_centre(kernel_id, dim):
    h = 0.02
    alpha_d = kernel_norm(kernel_id, dim, h)
    assert kernel_dwdr(kernel_id, 0.0, alpha_d, h) == 0.0


@pytest.mark.parametrize("kernel_id", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_factor_is_dwdr_over_r_and_finite_for_a_coincident_pair(kernel_id, dim):
    """f = (dW/dr)/r, written without dividing by r, agrees with kernel_dwdr(r/h)/r on both
    sides of the cubic's knot at q = 1, vanishes from the support on, and at r = 0 takes
    its finite limit: two particles on the same spot, which float32 positions can reach
    exactly, give f r_ab = 0, not 0/0."""
    h = 0.02
    alpha_d = kernel_norm(kernel_id, dim, h)
    inv_h, grad_norm = 1.0 / h, alpha_d / (h * h)
    for r in (1e-9, 0.3 * h, 0.999 * h, h, 1.001 * h, 1.7 * h, 1.999 * h):
        assert gradient_factor(kernel_id, r, inv_h, grad_norm) == pytest.approx(
            kernel_dwdr(kernel_id, r / h, alpha_d, h) / r, rel=1e-12)
    for r in (2.0 * h, 2.5 * h):
        assert gradient_factor(kernel_id, r, inv_h, grad_norm) == 0.0
    at_zero = gradient_factor(kernel_id, 0.0, inv_h, grad_norm)
    limit = kernel_dwdr(kernel_id, 1e-9, alpha_d, h) / (1e-9 * h)
    assert np.isfinite(at_zero) and at_zero == pytest.approx(limit, rel=1e-8)


@pytest.mark.parametrize("name", ["wendland", "cubic"])
@pytest.mark.parametrize("dim", [2, 3])
def test_reference_kernels_equal_the_numpy_kernels_to_the_bit(name, dim):
    """twinsph/kernels.py, the host's and the checks' kernels, and the reference's Numba
    kernels give the same bits at every q, inside the support and beyond it."""
    from twinsph import kernels as host

    kernel_id = {"wendland": WENDLAND, "cubic": CUBIC}[name]
    h = 0.0137
    alpha_d = kernel_norm(kernel_id, dim, h)
    assert alpha_d == host.kernel_norm(name, dim, h)
    q = np.random.default_rng(5).uniform(0.0, 2.5, 2000)
    q[:3] = (0.0, 1.0, 2.0)
    w = host.kernel_w(name, q, alpha_d)
    dw = host.kernel_dwdr(name, q, alpha_d, h)
    assert np.array_equal(w, [kernel_w(kernel_id, float(qi), alpha_d) for qi in q])
    assert np.array_equal(dw, [kernel_dwdr(kernel_id, float(qi), alpha_d, h) for qi in q])
    assert host.kernel_w(name, float(q[7]), alpha_d) == w[7]
