"""dam-break: a water column collapsing onto the dry floor of a tank.

Geometry (SI units, y vertical, z the second horizontal axis in 3D): the column
[0, a] x [0, H] (x [0, depth_z]) fills the corner of the open-top tank [0, L] x [0, tank_height]
(x [0, depth_z]), flush against its left face and floor (`Scene.add_tank` puts the wall
particles just outside the faces). It starts at rest with the density of still water
(docs/theory.md section 3), in hydrostatic equilibrium but for the missing dam on its right.

Defaults: the geometry of Koshizuka & Oka (1996), a = 0.146 m, H = 2a, L = 4a, which is
Martin & Moyce's (1952) n^2 = H/a = 2 column; tank_height = 3H leaves room for the run-up
on the far wall. dx = min(a, H)/20; t_end = 7.5 sqrt(H/g) (1.29 s by default: the front
reaches the far wall near t sqrt(2g/a) = 3, t = 0.26 s, and sloshes back); c0 = 10 sqrt(2 g H)
(the scene's rule, H = column height; 23.9 m/s by default). The scheme's own defaults hold
otherwise (alpha = 0.02, delta = 0.1).

Presets: "martin-moyce" (the default n^2 = 2 set), "square" (n^2 = 1, H = a, tank 6a long so
the square-column front data, which reach x = 5a, fit), "buchner" (Buchner 2002: H = 0.6 m,
a = 2H = 1.2 m, tank 5.366 H = 3.22 m long).
"""

from __future__ import annotations

import math

from ..scene import Scene
from .spec import Case, Param, invalid

G = 9.81  # standard gravity [m/s^2], the scene's default
T_END_SCALED = 7.5  # suggested run length in units of sqrt(H/g); Buchner's data reach 7.3

PARAMETERS = {
    "column_width": Param(0.146, "column base width a [m] (Koshizuka & Oka 1996: 0.146)"),
    "column_height": Param(None, "column height H [m]; default 2 a (n^2 = 2)", "positive_or_none"),
    "tank_length": Param(None, "tank length L along x [m]; default 4 a", "positive_or_none"),
    "tank_height": Param(
        None, "tank wall height [m]; default 3 H (room for the run-up)", "positive_or_none"
    ),
    "depth_z": Param(
        None, "tank and column extent along z [m] (3D); default a", "positive_or_none", only_3d=True
    ),
}

PRESETS = {
    "martin-moyce": {"column_width": 0.146, "column_height": 0.292, "tank_length": 0.584},
    "square": {"column_width": 0.146, "column_height": 0.146, "tank_length": 0.876},
    "buchner": {"column_width": 1.2, "column_height": 0.6, "tank_length": 5.366 * 0.6},
}

SOURCES = (
    "Martin, J.C. & Moyce, W.J. (1952) Phil. Trans. R. Soc. Lond. A 244:312-324",
    "Koshizuka, S. & Oka, Y. (1996) Nucl. Sci. Eng. 123:421-434",
    "Buchner, B. (2002) PhD thesis, TU Delft",
)


def derive(p: dict, dim: int) -> None:
    """Fill the derived defaults of the column and tank, and check they fit together."""
    a = p["column_width"]
    if p["column_height"] is None:
        p["column_height"] = 2.0 * a
    if p["tank_length"] is None:
        p["tank_length"] = 4.0 * a
    if p["tank_height"] is None:
        p["tank_height"] = 3.0 * p["column_height"]
    if dim == 3 and p["depth_z"] is None:
        p["depth_z"] = a
    if p["tank_length"] <= a:
        raise invalid("tank_length", p["tank_length"], f"expected > column_width = {a}")
    if p["tank_height"] < p["column_height"]:
        raise invalid(
            "tank_height", p["tank_height"], f"expected >= column_height = {p['column_height']}"
        )


def features(p: dict, dim: int) -> dict[str, float]:
    """The column's extents [m], which the fluid lattice must resolve."""
    out = {"column_width": p["column_width"], "column_height": p["column_height"]}
    if dim == 3:
        out["depth_z"] = p["depth_z"]
    return out


def default_dx(p: dict, dim: int) -> float:
    """min(a, H) / 20 [m]: 20 particles across the column's shorter side."""
    return min(p["column_width"], p["column_height"]) / 20.0


def scheme(p: dict, dim: int, overrides: dict) -> dict:
    """The dam break uses the scene's defaults throughout."""
    return {}


def t_end(p: dict, dim: int) -> float:
    """7.5 sqrt(H/g) [s]: impact on the far wall and the first slosh back."""
    return T_END_SCALED * math.sqrt(p["column_height"] / G)


def sound_speed(p: dict, dim: int) -> float:
    """c0 = 10 sqrt(2 g H) [m/s], the scene's rule with H the column height."""
    return 10.0 * math.sqrt(2.0 * G * p["column_height"])


def add_column_and_tank(scene: Scene, p: dict) -> Scene:
    """The hydrostatic column against the left wall and the floor, and the tank around it."""
    depth = (p["depth_z"],) if scene.dim == 3 else ()
    origin = (0.0,) * scene.dim
    scene.add_fluid_box(origin, (p["column_width"], p["column_height"], *depth), hydrostatic=True)
    scene.add_tank(origin, (p["tank_length"], p["tank_height"], *depth))
    return scene


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """The dam-break scene."""
    return add_column_and_tank(Scene(dim, dx, **scheme_params), p)


CASE = Case(
    name="dam-break",
    summary="water column collapsing onto a dry tank floor (Martin & Moyce 1952, "
    "Koshizuka & Oka 1996, Buchner 2002)",
    parameters=PARAMETERS,
    dx_rule="min(column_width, column_height) / 20",
    derive=derive,
    features=features,
    default_dx=default_dx,
    scheme=scheme,
    t_end=t_end,
    sound_speed=sound_speed,
    build=build,
    presets=PRESETS,
    sources=SOURCES,
)
