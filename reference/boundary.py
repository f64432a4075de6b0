"""The Monaghan (2005) repulsive boundary law, one law for fluid-wall, fluid-body, body-wall
and body-body contact (docs/theory.md section 6.2, the form PySPH's MonaghanBoundaryForce uses):

    f_a = m_k / (m_a + m_k) * Gamma(y) * chi(x) * n_k          (force per unit mass on a)
    y = r_ak . n_k (normal distance),  Gamma(y) = (beta / y) Phi(y / h),  beta = 0.02 c0^2
    Phi(q) = 2/3 (0 < q <= 2/3), 2q (1 - 3q/4) (2/3 < q <= 1), (2 - q)^2 / 2 (1 < q < 2)

The tangential weight chi is a hat of the boundary spacing Delta p, chi = 1 - |x| / Delta p:
on a flat lattice in 3D the product of the hats along the two lattice directions (so the
weights of a face sum to one and a particle sliding along it feels a constant force); on a
curved surface (and in 2D) the hat of the whole tangential distance.
"""

from numba import njit

TWO_THIRDS = 2.0 / 3.0


@njit(cache=True, inline="always")
def monaghan_phi(q):
    """Phi(q) of Monaghan (2005), zero outside 0 < q < 2."""
    if q <= 0.0 or q >= 2.0:
        return 0.0
    if q <= TWO_THIRDS:
        return TWO_THIRDS
    if q <= 1.0:
        return 2.0 * q * (1.0 - 0.75 * q)
    s = 2.0 - q
    return 0.5 * s * s


@njit(cache=True, inline="always")
def boundary_strength(rak, k, frames, h, beta):
    """Gamma(y) chi(x) for a particle at r_ak = r_a - r_k from boundary particle k [m/s^2],
    k's surface frame in `frames` (reference/arrays.py SurfaceFrames).

    Zero on the far side of the surface (y <= 0) and beyond y = 2h.
    """
    normal, tangent1, tangent2 = frames.normal, frames.tangent1, frames.tangent2
    spacing, curved = frames.spacing, frames.curved
    dim = rak.shape[0]
    y = 0.0
    for d in range(dim):
        y += rak[d] * normal[k, d]
    if y <= 0.0 or y >= 2.0 * h:
        return 0.0
    gamma = beta / y * monaghan_phi(y / h)
    if dim == 2:
        x1 = 0.0
        for d in range(dim):
            x1 += rak[d] * tangent1[k, d]
        chi = 1.0 - abs(x1) / spacing[k, 0]
    elif curved[k]:
        xt2 = 0.0
        for d in range(dim):
            t = rak[d] - y * normal[k, d]
            xt2 += t * t
        chi = 1.0 - xt2**0.5 / spacing[k, 0]
    else:
        x1 = 0.0
        x2 = 0.0
        for d in range(dim):
            x1 += rak[d] * tangent1[k, d]
            x2 += rak[d] * tangent2[k, d]
        chi1 = 1.0 - abs(x1) / spacing[k, 0]
        chi2 = 1.0 - abs(x2) / spacing[k, 1]
        if chi1 <= 0.0 or chi2 <= 0.0:
            return 0.0
        chi = chi1 * chi2
    if chi <= 0.0:
        return 0.0
    return gamma * chi
