"""dam-break-body: the dam-break wave strikes a movable rigid box resting on the tank floor.

The column and tank are those of `dam-break` (same parameters, presets, dx, t_end and c0).
A rigid box (a rectangle in 2D; in 3D a box centred in z, `body_depth_z` deep, by default as
deep as it is wide, so the water flows round it as well as over it) stands on the dry floor
downstream of the column, its centre at x = body_position_x. The default box, a/2 square
(10 dx), ran the default 2D case to t_end on the reference backend; an a/4 box (5 dx)
tumbled against the floor and crushed a fluid particle out of the density band at 0.28 s.

With boundary='adami' the box is made of particles that carry the fluid's pressure
(docs/theory.md) and stands where the contact springs hold it, one spacing above the floor's
face (twinsph.parameters.contact_resting_gap), so the wave runs under it as well. With
the repulsive walls it does not touch the floor: the repulsive boundary law holds it off
(Monaghan 2005, docs/theory.md section 6.2). It starts at the gap above the floor's
particle row where that law carries its weight, so it rests there instead of being thrown
up at the start (placed one dx above the row, a box left the floor at 1.2 m/s); at the
defaults the gap is 2.2 dx. With
density 800 kg/m^3 the box floats once the water around it is 0.8 of its height deep, so
the wave lifts it as well as pushing it.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import body_surface, build_particles
from ..parameters import contact_resting_gap
from ..particles import WALL
from ..scene import Scene
from . import dam_break
from .spec import Case, Param, invalid

PARAMETERS = {
    **dam_break.PARAMETERS,
    "body_size": Param(None, "box width and height (w, h) [m]; default (a/2, a/2)", "size_or_none"),
    "body_position_x": Param(
        None,
        "x of the box centre [m]; default 0.625 L (2.5 a in the default 4a tank)",
        "positive_or_none",
    ),
    "body_density": Param(800.0, "box density [kg/m^3] (lighter than water: the wave lifts it)"),
    "body_depth_z": Param(
        None,
        "box extent along z [m] (3D), centred in the tank; default w",
        "positive_or_none",
        only_3d=True,
    ),
}


def derive(p: dict, dim: int) -> None:
    """Fill the derived defaults and check the box stands in the tank, clear of the column."""
    dam_break.derive(p, dim)
    a, length = p["column_width"], p["tank_length"]
    if p["body_size"] is None:
        p["body_size"] = (0.5 * a, 0.5 * a)
    if p["body_position_x"] is None:
        p["body_position_x"] = 0.625 * length
    w, h = p["body_size"]
    x = p["body_position_x"]
    if x - 0.5 * w <= a:
        raise invalid(
            "body_position_x",
            x,
            f"expected the box's left face x - w/2 > "
            f"column_width = {a} (the box stands clear of the column)",
        )
    if x + 0.5 * w >= length:
        raise invalid("body_position_x", x, f"expected x + w/2 < tank_length = {length}")
    if h >= p["tank_height"]:
        raise invalid("body_size[1]", h, f"expected < tank_height = {p['tank_height']}")
    if dim == 3:
        if p["body_depth_z"] is None:
            p["body_depth_z"] = w
        if p["body_depth_z"] >= p["depth_z"]:
            raise invalid("body_depth_z", p["body_depth_z"], f"expected < depth_z = {p['depth_z']}")


def features(p: dict, dim: int) -> dict[str, float]:
    """The column's extents and the box's sides [m]."""
    out = dam_break.features(p, dim)
    out["body_size[0]"], out["body_size[1]"] = p["body_size"]
    if dim == 3:
        out["body_depth_z"] = p["body_depth_z"]
    return out


def monaghan_phi(q: np.ndarray) -> np.ndarray:
    """Phi(q) of the Monaghan (2005) boundary law (docs/theory.md section 6.2), zero outside
    0 < q < 2."""
    q = np.asarray(q, dtype=float)
    near = np.where(q <= 1.0, 2.0 * q * (1.0 - 0.75 * q), 0.5 * (2.0 - q) ** 2)
    phi = np.where(q <= 2.0 / 3.0, 2.0 / 3.0, near)
    return np.where((q > 0.0) & (q < 2.0), phi, 0.0)


def floor_height(scene: Scene) -> float:
    """Height y [m] of the lowest wall particles of the scene: the floor's particle row."""
    particles, _ = build_particles(scene, scene.resolve())
    return float(particles.x[particles.kind == WALL, 1].min())


def resting_gap(scene: Scene, size: tuple[float, ...], density: float) -> float:
    """Gap [m] between the floor's particle row and the bottom of a box of `size` [m]
    resting on it.

    The box rests where the floor's repulsion on its particles within 2h carries its
    weight (Monaghan 2005; docs/theory.md section 6.2; the hat weights chi of a flat floor sum
    to one):
        sum_a m_a m_k / (m_a + m_k) Gamma(y_a) = M |g|,
        Gamma(y) = 0.02 c0^2 / y Phi(y / h),
    with m_k = rho0 dx^d a wall particle's mass and m_a = M / n_a a body particle's.
    Gamma falls with y, so the root is found by bisection on 0 < gap < 2h.
    """
    params = scene.resolve()
    shape = "rectangle" if scene.dim == 2 else "box"
    surface = body_surface(shape, size, scene.dx)
    mass = density * math.prod(size)
    weight = mass * math.sqrt(sum(g * g for g in params.gravity))
    m_body = mass / len(surface.x)
    m_wall = params.rho0 * scene.dx**scene.dim
    reduced = m_body * m_wall / (m_body + m_wall)
    heights = surface.x[:, 1] - surface.x[:, 1].min()
    beta = 0.02 * params.c0**2

    def lift(gap: float) -> float:
        y = gap + heights
        return float(np.sum(reduced * beta / y * monaghan_phi(y / params.h)))

    low, high = 1e-9 * params.h, 2.0 * params.h
    if weight <= 0.0:
        return high
    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if lift(mid) > weight else (low, mid)
    return 0.5 * (low + high)


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """The dam-break scene with the box resting on the floor."""
    scene = dam_break.add_column_and_tank(Scene(dim, dx, **scheme_params), p)
    w, h = p["body_size"]
    size = (w, h, p["body_depth_z"]) if dim == 3 else (w, h)
    if scene.resolve().boundary == "adami":
        bottom = contact_resting_gap(scene.resolve())  # where the contact springs hold it
    else:
        bottom = floor_height(scene) + resting_gap(scene, size, p["body_density"])
    centre = [p["body_position_x"], bottom + 0.5 * h]
    if dim == 3:
        centre.append(0.5 * p["depth_z"])
    scene.add_body("rectangle" if dim == 2 else "box", centre, size, density=p["body_density"])
    return scene


CASE = Case(
    name="dam-break-body",
    summary="dam-break wave striking a movable rigid box resting on the tank floor",
    parameters=PARAMETERS,
    dx_rule=dam_break.CASE.dx_rule,
    derive=derive,
    features=features,
    default_dx=dam_break.default_dx,
    scheme=dam_break.scheme,
    t_end=dam_break.t_end,
    sound_speed=dam_break.sound_speed,
    build=build,
    presets=dam_break.PRESETS,
    sources=dam_break.SOURCES + ("Monaghan, J.J. (2005) Rep. Prog. Phys. 68:1703-1759",),
)
