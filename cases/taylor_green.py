"""taylor-green: the periodic decaying vortex (Taylor & Green 1937), no walls, no gravity.

2D (docs/theory.md section 9): the periodic square [0, L]^2 with
    u = -U cos(2 pi x/L) sin(2 pi y/L),   v = U sin(2 pi x/L) cos(2 pi y/L),
which decays as U exp(-8 pi^2 nu t / L^2) with nu = U L / Re.
3D: the classic initial field on the periodic cube [0, 2 pi L]^3 (wavenumber 1/L, the
convention of Brachet et al. 1983)
    u = U sin(x/L) cos(y/L) cos(z/L),   v = -U cos(x/L) sin(y/L) cos(z/L),   w = 0,
with nu = U L / Re; it has no closed-form decay.
Particles sit on the lattice lo + (i + 1/2) dx with the analytic velocity, density rho0
(the scene has no way to start from the analytic pressure; it builds up in the first steps).

Scheme: u_ref = U, c0 = 10 U, nu = U L / Re (laminar viscosity, Morris et al. 1997),
alpha = 0, gravity zero, periodic on every axis over the domain above. Background pressure
p_background = rho0 U^2, twice the depth of the vortex's lowest pressure -rho0 U^2 / 2, so
the pressure stays positive (no tensile instability, Swegle et al. 1995) while the background
adds little to the pressure force's zero-order error. PySPH's taylor_green.py uses
c0^2 rho0 (100 times larger) with its transport-velocity scheme, where the background
pressure drives the particle shift; in this solver's momentum equation that value
disorders the particles and stopped the default run at t = 0.8 s (density out of band).
Defaults: U = 1 m/s, L = 1 m, Re = 100; dx = L/50 in 2D (50 x 50 particles), 2 pi L/32 in
3D (32^3); t_end = 2 L/U in 2D (max|u| falls to exp(-16 pi^2/100) = 0.21 U), 10 L/U in 3D.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import lattice_points
from ..scene import Scene
from .spec import Case, Param, invalid

RHO0 = 1000.0  # the scene's default reference density [kg/m^3]

PARAMETERS = {
    "velocity": Param(1.0, "velocity amplitude U [m/s]"),
    "length": Param(1.0, "length scale L [m]: the 2D period; the 3D cube is 2 pi L"),
    "reynolds": Param(100.0, "Reynolds number Re = U L / nu"),
}

SOURCES = (
    "Taylor, G.I. & Green, A.E. (1937) Proc. R. Soc. Lond. A 158:499-521",
    "Brachet, M.E. et al. (1983) J. Fluid Mech. 130:411-452",
    "Morris, J.P., Fox, P.J. & Zhu, Y. (1997) J. Comput. Phys. 136:214-226",
    "Swegle, J.W., Hicks, D.L. & Attaway, S.W. (1995) J. Comput. Phys. 116:123-134",
)


def derive(p: dict, dim: int) -> None:
    """Nothing is derived: every parameter has a value."""


def side(p: dict, dim: int) -> float:
    """Side of the periodic domain [m]: L in 2D, 2 pi L in 3D."""
    return p["length"] if dim == 2 else 2.0 * math.pi * p["length"]


def features(p: dict, dim: int) -> dict[str, float]:
    """The domain's side [m]."""
    return {"domain side": side(p, dim)}


def default_dx(p: dict, dim: int) -> float:
    """L/50 in 2D, 2 pi L/32 in 3D [m]."""
    return side(p, dim) / (50 if dim == 2 else 32)


def scheme(p: dict, dim: int, overrides: dict) -> dict:
    """Laminar viscosity, no artificial viscosity, no gravity, periodic on all axes, the
    background pressure rho0 U^2 (with the rho0 in effect), and particle shifting (Sun et al.
    2017): without it the lattice disorders and max|u| halves near t = 0.3 L/U (measured)."""
    U, L = p["velocity"], p["length"]
    rho0 = overrides.get("rho0", RHO0)
    return {
        "u_ref": U,
        "c0": 10.0 * U,
        "p_background": rho0 * U**2,
        "nu": U * L / p["reynolds"],
        "alpha": 0.0,
        "shifting": True,
        "gravity": (0.0,) * dim,
        "periodic": tuple(range(dim)),
        "domain": ((0.0,) * dim, (side(p, dim),) * dim),
    }


def t_end(p: dict, dim: int) -> float:
    """2 L/U in 2D, 10 L/U in 3D [s]."""
    return (2.0 if dim == 2 else 10.0) * p["length"] / p["velocity"]


def sound_speed(p: dict, dim: int) -> float:
    """c0 = 10 U [m/s], set by the case."""
    return 10.0 * p["velocity"]


def velocity_field(x: np.ndarray, p: dict) -> np.ndarray:
    """The initial velocity [m/s] at positions x (n, d) [m]: 2D Taylor-Green or 3D classic."""
    U, L = p["velocity"], p["length"]
    v = np.zeros_like(x)
    if x.shape[1] == 2:
        kx, ky = 2.0 * math.pi * x[:, 0] / L, 2.0 * math.pi * x[:, 1] / L
        v[:, 0] = -U * np.cos(kx) * np.sin(ky)
        v[:, 1] = U * np.sin(kx) * np.cos(ky)
    else:
        kx, ky, kz = (x[:, i] / L for i in range(3))
        v[:, 0] = U * np.sin(kx) * np.cos(ky) * np.cos(kz)
        v[:, 1] = -U * np.cos(kx) * np.sin(ky) * np.cos(kz)
    return v


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """The lattice filling the periodic domain with the initial vortex velocity."""
    length = side(p, dim)
    count = length / dx
    if abs(count - round(count)) > 1e-6 * count:
        raise invalid(
            "dx",
            dx,
            f"expected the domain side {length:.6g} m over dx to be a whole "
            f"number, e.g. dx = {length / max(1, round(count)):.6g} m",
        )
    scene = Scene(dim, dx, **scheme_params)
    x = lattice_points((0.0,) * dim, (length,) * dim, dx)
    scene.add_fluid_particles(x, velocity_field(x, p))
    return scene


CASE = Case(
    name="taylor-green",
    summary="periodic decaying vortex, Re = 100 (Taylor & Green 1937)",
    parameters=PARAMETERS,
    dx_rule="length / 50 (2D), 2 pi length / 32 (3D)",
    derive=derive,
    features=features,
    default_dx=default_dx,
    scheme=scheme,
    t_end=t_end,
    sound_speed=sound_speed,
    build=build,
    sources=SOURCES,
)
