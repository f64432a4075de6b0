"""hydrostatic: still water in a tank, which should stay still.

Water of depth H at rest in an open-top tank of width W (x) and wall height 1.5 H, started
with the density of still water (docs/theory.md section 3), so its pressure is
p = rho0 g (H - y) from the first step. The validation target (Adami et al. 2012, section 6; PySPH's
hydrostatic_tank.py): the pressure stays linear in depth and the water at rest.

Defaults: H = 0.5 m, W = 2H, 3D tank W along z as well (a square pool), dx = H/25 (the
issue tests' set-up), t_end = 2 s, c0 = 10 sqrt(2 g H) = 31.3 m/s (the scene's rule). The case
sets no scheme parameter; pass `damping_time` (a scheme parameter) to settle the water first.
"""

from __future__ import annotations

import math

from ..scene import Scene
from .spec import Case, Param, invalid

G = 9.81  # standard gravity [m/s^2], the scene's default

PARAMETERS = {
    "water_depth": Param(0.5, "still-water depth H [m]"),
    "tank_width": Param(None, "tank extent along x [m]; default 2 H", "positive_or_none"),
    "tank_height": Param(None, "tank wall height [m]; default 1.5 H", "positive_or_none"),
    "depth_z": Param(
        None, "tank extent along z [m] (3D); default tank_width", "positive_or_none", only_3d=True
    ),
}

SOURCES = ("Adami, S., Hu, X.Y. & Adams, N.A. (2012) J. Comput. Phys. 231:7057-7075",)


def derive(p: dict, dim: int) -> None:
    """Fill the tank's derived extents and check the water fits in it."""
    H = p["water_depth"]
    if p["tank_width"] is None:
        p["tank_width"] = 2.0 * H
    if p["tank_height"] is None:
        p["tank_height"] = 1.5 * H
    if dim == 3 and p["depth_z"] is None:
        p["depth_z"] = p["tank_width"]
    if p["tank_height"] < H:
        raise invalid("tank_height", p["tank_height"], f"expected >= water_depth = {H}")


def features(p: dict, dim: int) -> dict[str, float]:
    """The water's extents [m]."""
    out = {"water_depth": p["water_depth"], "tank_width": p["tank_width"]}
    if dim == 3:
        out["depth_z"] = p["depth_z"]
    return out


def default_dx(p: dict, dim: int) -> float:
    """H / 25 [m]."""
    return p["water_depth"] / 25.0


def scheme(p: dict, dim: int, overrides: dict) -> dict:
    """The scene's defaults throughout (damping_time stays off unless passed)."""
    return {}


def t_end(p: dict, dim: int) -> float:
    """2 s at H = 0.5 m, scaled with sqrt(H) (about 9 sqrt(H/g))."""
    return 2.0 * math.sqrt(p["water_depth"] / 0.5)


def sound_speed(p: dict, dim: int) -> float:
    """c0 = 10 sqrt(2 g H) [m/s], the scene's rule."""
    return 10.0 * math.sqrt(2.0 * G * p["water_depth"])


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """The still water filling the tank's floor, and the tank."""
    scene = Scene(dim, dx, **scheme_params)
    depth = (p["depth_z"],) if dim == 3 else ()
    origin = (0.0,) * dim
    scene.add_fluid_box(origin, (p["tank_width"], p["water_depth"], *depth), hydrostatic=True)
    scene.add_tank(origin, (p["tank_width"], p["tank_height"], *depth))
    return scene


CASE = Case(
    name="hydrostatic",
    summary="still water in a tank at rest under gravity (pressure rho0 g (H - y))",
    parameters=PARAMETERS,
    dx_rule="water_depth / 25",
    derive=derive,
    features=features,
    default_dx=default_dx,
    scheme=scheme,
    t_end=t_end,
    sound_speed=sound_speed,
    build=build,
    sources=SOURCES,
)
