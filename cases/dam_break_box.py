"""dam-break-box: a dam break striking a fixed box on the tank floor (SPHERIC test 2).

The experiment at MARIN reported by Kleefsman et al. (2005) and set as SPHERIC benchmark
test 2, "dam break with an obstacle" (Issa & Violeau 2006). SI units; x along the tank, y up
(gravity along -y), z across:

- the tank [0, 3.22] x [0, 1] x [0, 1] m (`Scene.add_tank`: open at the top, the walls
  1 m high);
- the water column [1.992, 3.22] x [0, 0.55] x [0, 1] m, 1.228 m long and 0.55 m deep
  against the far wall x = 3.22, across the whole width, at rest with the density of still
  water (docs/theory.md section 3);
- the box [0.6635, 0.8245] x [0, 0.161] x [0.2985, 0.7015] m: 0.161 m along x, 0.161 m high
  and 0.403 m across, standing on the floor 0.6635 m from the near wall x = 0, centred
  across, held still (`fixed=True`). Its face x = 0.8245 (the front face) looks at the column,
  1.1675 m away.

Gauges (`twinsph.cases.gauges`, written to gauges.csv when a run is given them, as
`twinsph run` does): the pressure sensors P1-P8 and the water-height gauges H1-H4 of the
experiment, in that order, so that column `p_K [Pa]` is sensor P(K+1) and `height_K [m]`
gauge H(K+1) (run.json's `gauges` says where each samples):

- P1-P4 on the front face x = 0.8245 at y = 0.021, 0.061, 0.101, 0.141 m; P5-P8 on the top
  y = 0.161 at x = 0.8035, 0.7635, 0.7235, 0.6835 m (0.021 m behind the front edge, then every
  0.04 m); all on the centre plane z = 0.5. Each probe stands one spacing dx off its face,
  into the water, half a spacing beyond the fluid's first row (which starts dx/2 off the
  face, the box's outer layer lying dx/2 inside it; with boundary='repulsive' the box's
  particles sit on its faces and the fluid starts dx off them, at the probe); it reaches
  the sensor's place as dx -> 0. A probe with no water within 2h reads NaN (dry).
- H1-H4 at x = 0.496, 0.992, 1.488 m (between the near wall and the column; H1 behind the
  box, H2 in front of it) and x = 2.638 m (in the reservoir). In 3D each reads the water's
  height at (x, z = 0.5 m), on the tank's centre line (the set-ups cited give the gauges' x
  alone), from the fluid within dx of that point along both axes (`twinsph.gauges`); in 2D
  at x.

The positions are those of the SPHERIC test 2 description as two public set-ups of the test
lay them out: the box (centred across) in both AQUAgpusph's and Lethe's, the pressure
sensors (on the centre plane) in AQUAgpusph's, the height gauges in Lethe's (AQUAgpusph puts
H1-H4 0.032 m nearer the near wall). Both read the experiment's data file with its three tank
height columns in the other order (its first is the gauge nearest the column, x = 1.488 m).

The 2D case is the x-y slice of the same scene at the centre plane: a 0.161 m square on the
floor, which the wave cannot pass round as it does in 3D, so the pressures on it are not
the experiment's.

The box's particles each carry the water's mass of their lattice cell, as the tank's wall
particles do (twinsph/geometry.py): with the default walls they fill the box a support deep
and carry the fluid's pressure; with boundary='repulsive' they lie on its faces and hold the
water off as the walls do (the factor m_k / (m_a + m_k) = 1/2 of the Monaghan 2005 boundary
law, docs/theory.md section 6.2, at every spacing). The box being fixed, its mass serves
nothing else.

Defaults: dx = box height / 10 = 0.0161 m (10 spacings across the box; 160 000 fluid and
about 210 000 particles in all in 3D, 2 584 fluid in 2D); t_end = 1 s: the front strikes the
box near t = 0.4 s (in the 2D slice at the default dx, P1 is wet from t = 0.41 s) and throws
the water up its front face (pass --t-end 6 for the experiment's whole record); c0 =
10 sqrt(2 g H) = 32.9 m/s, the scene's rule with H = 0.55 m. The scheme's own defaults hold
otherwise, the wall model among them. Gauges are sampled every t_end/200 by default (5 ms):
a finer `sample_interval` resolves the impact's peak.
"""

from __future__ import annotations

import math

from ..gauges import Gauges
from ..geometry import body_surface
from ..scene import Scene
from .spec import Case, Param

G = 9.81  # standard gravity [m/s^2], the scene's default

TANK_LENGTH, TANK_HEIGHT, TANK_WIDTH = 3.22, 1.0, 1.0  # [m], along x, y, z
COLUMN_LENGTH, COLUMN_HEIGHT = 1.228, 0.55  # [m], against the far wall x = TANK_LENGTH
BOX_NEAR_X = 0.6635  # the box's face nearest the wall x = 0 [m]
BOX_SIZE = (0.161, 0.161, 0.403)  # along x, y (height), z [m]
BOX_FRONT_X = BOX_NEAR_X + BOX_SIZE[0]  # 0.8245 m, the face that looks at the column
CENTRE_Z = 0.5 * TANK_WIDTH
T_END = 1.0  # suggested run length [s]

#: Pressure sensors: name -> (a point on the box's surface [m], the face's outward normal).
PRESSURE_SENSORS = {
    **{f"P{k + 1}": ((BOX_FRONT_X, 0.021 + 0.04 * k, CENTRE_Z), (1.0, 0.0, 0.0))
       for k in range(4)},
    **{f"P{k + 5}": ((BOX_FRONT_X - 0.021 - 0.04 * k, BOX_SIZE[1], CENTRE_Z), (0.0, 1.0, 0.0))
       for k in range(4)},
}
#: Water-height gauges: name -> x [m] (in 3D on the centre line z = CENTRE_Z).
HEIGHT_GAUGES = {"H1": 0.496, "H2": 0.992, "H3": 1.488, "H4": 2.638}

PARAMETERS: dict[str, Param] = {}  # the benchmark's geometry is fixed

SOURCES = (
    "Kleefsman, K.M.T., Fekken, G., Veldman, A.E.P., Iwanowski, B. & Buchner, B. (2005) "
    "J. Comput. Phys. 206:363-393",
    "Issa, R. & Violeau, D. (2006) SPHERIC test case 2: 3D dambreaking, release 1.1",
)


def derive(p: dict, dim: int) -> None:
    """The benchmark's geometry is fixed: nothing to derive."""


def features(p: dict, dim: int) -> dict[str, float]:
    """The column's and the box's extents [m], which the lattice must resolve."""
    out = {"column length": COLUMN_LENGTH, "column height": COLUMN_HEIGHT,
           "box length": BOX_SIZE[0], "box height": BOX_SIZE[1]}
    if dim == 3:
        out["box width"] = BOX_SIZE[2]
    return out


def default_dx(p: dict, dim: int) -> float:
    """The box's height / 10 [m]: 10 particle spacings across the box."""
    return BOX_SIZE[1] / 10.0


def scheme(p: dict, dim: int, overrides: dict) -> dict:
    """The scene's defaults, the wall model among them, but for on_leave = 'drop': the tank
    is open at the top, and the sheet the impact throws up the near wall flies over it (2D,
    dx = 0.004 m, t = 0.79 s), as it leaves the experiment's tank."""
    return {"on_leave": "drop"}


def t_end(p: dict, dim: int) -> float:
    """1 s [s]: the impact on the box and what it throws up."""
    return T_END


def sound_speed(p: dict, dim: int) -> float:
    """c0 = 10 sqrt(2 g H) [m/s], the scene's rule with H the column height."""
    return 10.0 * math.sqrt(2.0 * G * COLUMN_HEIGHT)


def box_centre(dim: int) -> tuple[float, ...]:
    """The box's centre [m]: BOX_SIZE/2 above the floor, centred across in 3D."""
    centre = (BOX_NEAR_X + 0.5 * BOX_SIZE[0], 0.5 * BOX_SIZE[1], CENTRE_Z)
    return centre[:dim]


def build(p: dict, dim: int, dx: float, scheme_params: dict) -> Scene:
    """The tank, the column against its far wall and the fixed box on its floor."""
    scene = Scene(dim, dx, **scheme_params)
    column_lo = (TANK_LENGTH - COLUMN_LENGTH, 0.0, 0.0)[:dim]
    column_hi = (TANK_LENGTH, COLUMN_HEIGHT, TANK_WIDTH)[:dim]
    scene.add_fluid_box(column_lo, column_hi, hydrostatic=True)
    scene.add_tank((0.0,) * dim, (TANK_LENGTH, TANK_HEIGHT, TANK_WIDTH)[:dim])
    size = BOX_SIZE[:dim]
    shape = "box" if dim == 3 else "rectangle"
    # each surface particle a fluid particle's mass, as a wall particle (module docstring)
    particle_mass = scene.resolve().rho0 * dx**dim
    mass = particle_mass * len(body_surface(shape, size, dx).x)
    scene.add_body(shape, box_centre(dim), size, mass=mass, fixed=True)
    return scene


def gauges(p: dict, dim: int, dx: float) -> Gauges:
    """P1-P8 one spacing dx off the box's faces into the water, then H1-H4 (module
    docstring): `Gauges.pressure_points` (8, dim) [m] and `Gauges.height_at` (4,): x [m] in
    2D, (x, z) [m] on the centre line in 3D."""
    points = []
    for point, normal in PRESSURE_SENSORS.values():
        points.append(tuple(c + dx * n for c, n in zip(point[:dim], normal[:dim], strict=True)))
    heights = [x if dim == 2 else (x, CENTRE_Z) for x in HEIGHT_GAUGES.values()]
    return Gauges(pressure_points=points, height_at=heights)


CASE = Case(
    name="dam-break-box",
    summary="dam break striking a fixed box on the floor, with pressure sensors on the box "
    "and water-height gauges (Kleefsman et al. 2005; SPHERIC test 2)",
    parameters=PARAMETERS,
    dx_rule="box height / 10",
    derive=derive,
    features=features,
    default_dx=default_dx,
    scheme=scheme,
    t_end=t_end,
    sound_speed=sound_speed,
    build=build,
    gauges=gauges,
    sources=SOURCES,
)
