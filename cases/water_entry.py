"""water-entry: a buoyant ball (circle in 2D, sphere in 3D) entering still water.

The set-up of the half-buoyant cylinder test (Greenhow & Lin 1983, as re-plotted by Sun et
al. 2018; /work/shared/data water_entry_cylinder_rho500_*): D = 0.11 m, body density
500 kg/m^3, entry speed V0 = 2.955 m/s, water 0.3 m deep in a tank 1.0 m wide. The ball
starts touching the free surface (its lowest point at y = water_depth, the top of the fluid
box, half a spacing above the top fluid row), centred in x (and z), moving down at V0. The
water is at rest with the density of still water (docs/theory.md section 3). The data's scales:
T = t sqrt(g/D), Y = penetration of the centre / D.

Defaults: tank_height = water_depth + 2D (0.52 m; room for the splash); 3D tank 0.5 m along
z (the sphere 2.2 D from the z walls). dx = D/20 in 2D, D/10 in 3D (the 1 m x 0.3 m x 0.5 m
pool holds 110 000 fluid particles at D/10, 900 000 at D/20). Scheme: u_ref = V0, so
c0 = 10 max(sqrt(2 g H), V0) = 10 V0 = 29.55 m/s (H = water_depth); on_leave = 'drop',
since the splash jets (5 m/s at D/20) fly over the walls and out of the domain, which with
'stop' ended the default 2D run at t = 0.14 s. t_end = 2 sqrt(D/g)
= 0.21 s: the experiment reaches T = 1.13, the numerical curves T = 1.5.
No 3D sphere data came with the set-up; the 3D case is the same scene with a sphere.
"""

from __future__ import annotations

import math

from ..scene import Scene
from .spec import Case, Param, invalid

G = 9.81  # standard gravity [m/s^2], the scene's default
T_END_SCALED = 2.0  # suggested run length in units of sqrt(D/g)

PARAMETERS = {
    "diameter": Param(0.11, "ball diameter D [m]"),
    "body_density": Param(500.0, "ball density [kg/m^3] (500: half-buoyant)"),
    "entry_speed": Param(2.955, "downward speed V0 of the ball at first contact [m/s]"),
    "water_depth": Param(0.3, "still-water depth [m]"),
    "tank_width": Param(1.0, "tank extent along x [m]"),
    "tank_height": Param(
        None, "tank wall height [m]; default water_depth + 2 D", "positive_or_none"
    ),
    "depth_z": Param(0.5, "tank extent along z [m] (3D)", only_3d=True),
}

SOURCES = (
    "Greenhow, M. & Lin, W.-M. (1983) MIT Dept. of Ocean Engineering report",
    "Sun, P.N., Zhang, A.M., Marrone, S. & Ming, F. (2018) Appl. Ocean Res. 72:60-75",
)


def derive(p: dict, dim: int) -> None:
    """Fill the tank height and check the ball fits the tank."""
    if p["tank_height"] is None:
        p["tank_height"] = p["water_depth"] + 2.0 * p["diameter"]
    if p["tank_height"] <= p["water_depth"]:
        raise invalid(
            "tank_height", p["tank_height"], f"expected > water_depth = {p['water_depth']}"
        )
    spans = {"tank_width": p["tank_width"]}
    if dim == 3:
        spans["depth_z"] = p["depth_z"]
    for name, span in spans.items():
        if p["diameter"] >= span:
            raise invalid("diameter", p["diameter"], f"expected < {name} = {span}")


def features(p: dict, dim: int) -> dict[str, float]:
    """The ball's diameter and the water depth [m]."""
    return {"diameter": p["diameter"], "water_depth": p["water_depth"]}


def default_dx(p: dict, dim: int) -> float:
    """D/20 in 2D, D/10 in 3D [m]."""
    return p["diameter"] / (20.0 if dim == 2 else 10.0)


def scheme(p: dict, dim: int, overrides: dict) -> dict:
    """u_ref = entry speed, so the sound speed is ten times the fastest expected flow; splash
    that leaves the domain is dropped rather than stopping the run."""
    return {"u_ref": p["entry_speed"], "on_leave": "drop"}


def t_end(p: dict, dim: int) -> float:
    """2 sqrt(D/g) [s], past the end of the reference curves (T = 1.5)."""
    return T_END_SCALED * math.sqrt(p["diameter"] / G)


def sound_speed(p: dict, dim: int) -> float:
    """c0 = 10 max(sqrt(2 g H), V0) [m/s], H = water_depth."""
    return 10.0 * max(math.sqrt(2.0 * G * p["water_depth"]), p["entry_speed"])


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """Still water in the tank and the ball touching its surface, moving down."""
    scene = Scene(dim, dx, **scheme_params)
    depth = (p["depth_z"],) if dim == 3 else ()
    origin = (0.0,) * dim
    scene.add_fluid_box(origin, (p["tank_width"], p["water_depth"], *depth), hydrostatic=True)
    scene.add_tank(origin, (p["tank_width"], p["tank_height"], *depth))
    radius = 0.5 * p["diameter"]
    centre = (0.5 * p["tank_width"], p["water_depth"] + radius, *(0.5 * d for d in depth))
    velocity = (0.0, -p["entry_speed"], *(0.0 for _ in depth))
    scene.add_body(
        "circle" if dim == 2 else "sphere",
        centre,
        radius,
        density=p["body_density"],
        velocity=velocity,
    )
    return scene


CASE = Case(
    name="water-entry",
    summary="buoyant ball entering still water at 2.955 m/s (Greenhow & Lin 1983, Sun et al. 2018)",
    parameters=PARAMETERS,
    dx_rule="diameter / 20 (2D), diameter / 10 (3D)",
    derive=derive,
    features=features,
    default_dx=default_dx,
    scheme=scheme,
    t_end=t_end,
    sound_speed=sound_speed,
    build=build,
    sources=SOURCES,
)
