"""The scheme's parameters, grouped by what they concern (SI units).

A user sets them by flat names, one at a time (`Scene(cfl=0.1)`, `Scene.set`, `--set
cfl=0.1`), and run.json and checkpoints record them by those names. Inside the code each
name belongs to one group, a class that holds everything about its concern in one place:

==================  ==========================================================================
`Fluid`             rho0, c0, gamma, p_background: the fluid and its equation of state
`Flow`              gravity, u_ref: what drives the flow and its speed scale
`Smoothing`         kernel, h_over_dx: the kernel W and the smoothing length h
`Viscosity`         alpha, nu: artificial and laminar viscosity
`Density`           density_method, delta, delta_method, delta_lagged, shifting, density_band:
                    how the density evolves, what keeps it smooth and how far it may stray
`Integration`       integrator, cfl, damping_time: the time step
`Space`             periodic, domain, on_leave: the domain the particles live in
`Walls`             boundary, wall_slip: the tank walls' model and what their viscous
                    terms see
`NeighbourTable`    cells_per_support, table_skin: how neighbours are found (speed only)
==================  ==========================================================================

Each group is a frozen dataclass of its resolved values, and owns:

- `DOCS`: its names, each with one line on its meaning and default (`PARAMETER_DOCS`, the
  public list, is their union, group by group); `ADVANCED`: those that tune a detail most
  scenes leave alone, documented apart;
- `check(name, value, dim)`: one value checked as it is set, returned as the scene keeps it,
  or a ValueError naming the field, the value and what is valid;
- `resolve(given, ...)`: its values, each the given one or its default (the defaults that
  need the scene, gravity's dimension and c0's fluid height, are passed in by
  `Scene.resolve`);
- `refuse_combinations(...)`, where it has any: the combinations of its values with those of
  other groups, or with the scene's tanks and bodies, that cannot run (`Scene.resolve` asks
  the groups in a fixed order, so that a scene with two problems always hears of the same).

`Parameters`, what a run reads, holds the resolution (dim, dx, h) and one instance of each
group; every flat name is also a read-only attribute of it that reads the group owning the
name, so `params.cfl` is `params.integration.cfl`. The groups hold the values, rather than
being views of one flat record, so that each name is declared once, in its group, beside its
doc, its check and its default (`Parameters.RECORD_NAMES` repeats them only to keep the
records' order); the flat attributes keep the many places that read `params.cfl` as they
were, and the flat records (`Parameters.as_flat`, `Parameters.from_flat`) unchanged.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from operator import attrgetter
from typing import Any, ClassVar

from .checks import axes, bounds, choice, fail, finite, flag, non_negative, positive, vector
from .grid import MAX_CELLS_PER_SUPPORT, MAX_TABLE_SKIN

KERNELS = ("wendland", "cubic")
DENSITY_METHODS = ("continuity", "summation")
DELTA_METHODS = ("molteni", "fourtakas")
INTEGRATORS = ("verlet", "predictor-corrector", "verlet-dualsphysics")
ON_LEAVE = ("stop", "drop")
#: Wall models: Monaghan (2005) repulsive particles, dynamic boundary particles (DBC), or
#: the same layers with an extrapolated pressure (Adami, Hu & Adams 2012).
BOUNDARIES = ("repulsive", "dbc", "adami")
#: What the viscous terms of the fluid's pairs with wall and body particles see: each
#: particle's own velocity ('wall-velocity': 0 for a wall, a body's rigid velocity; what
#: DualSPHysics's mDBC calls SlipMode 'DBC vel=0'), or the no-slip velocity 2 v_w - v~_w
#: of Adami, Hu & Adams (2012), eqs. 22-23 ('no-slip', boundary 'adami' only).
WALL_SLIPS = ("wall-velocity", "no-slip")
#: wall_slip's default for each boundary model that has one: 'repulsive' walls take no
#: part in the viscous terms (only the Monaghan 2005 normal force), so they have none.
DEFAULT_WALL_SLIP = {"dbc": "wall-velocity", "adami": "wall-velocity"}
#: The walls' and bodies' model of a scene that names none: the generalised wall, which
#: carries the fluid's pressure (docs/decisions.md, "The default boundary"). The poster's
#: Monaghan-Kos walls are boundary='repulsive'.
DEFAULT_BOUNDARY = "adami"
#: The density diffusion of a scene that names none: Fourtakas et al. (2019)'s form, the
#: diffusion less its hydrostatic part, so that water at rest does not diffuse (DualSPHysics's
#: recommended form; docs/decisions.md, "The default density diffusion").
DEFAULT_DELTA_METHOD = "fourtakas"

#: Default h/dx per kernel: Wendland C2 1.5, cubic spline 1.3.
DEFAULT_H_OVER_DX = {"wendland": 1.5, "cubic": 1.3}


#: The damping ratio of one contact spring between a body's particle and a wall's or another
#: body's where bodies carry pressure (docs/theory.md section 13.4; reference/force.py
#: `contact_spring`): critical for the pair; a body resting on many contacts is damped
#: less, by the square root of the share of its particles' mass in contact.
CONTACT_DAMPING_RATIO = 1.0

#: The contact springs' rest length in lattice spacings. A body's outer particles and a
#: wall's sit dx/2 inside their surfaces, so at two spacings the surfaces rest one spacing
#: apart: one layer of fluid stays under a body on the floor and carries the pressure that
#: lifts a light one (at one spacing the faces touch, the fluid is sealed out and a block
#: lighter than water stays on the floor).
CONTACT_REST_SPACINGS = 2.0


def contact_law(params) -> tuple[float, float, float]:
    """The contact springs' (rest length d [m], stiffness omega^2 [1/s^2], damping
    2 zeta omega [1/s]) with omega = c0/h (docs/theory.md section 13.3), for every backend."""
    omega = params.c0 / params.h
    return (CONTACT_REST_SPACINGS * params.dx, omega**2,
            2.0 * CONTACT_DAMPING_RATIO * omega)


def contact_resting_gap(params) -> float:
    """The gap [m] between the surfaces of a body resting on a wall (or on another body)
    where bodies carry pressure: the springs' rest length less the two half spacings of the
    outer particles' inset."""
    return (CONTACT_REST_SPACINGS - 1.0) * params.dx

@dataclass(frozen=True)
class Fluid:
    """The fluid and its equation of state, p = B [(rho/rho0)^gamma - 1] + p_background with
    B = c0^2 rho0 / gamma (Monaghan 1994)."""

    rho0: float
    c0: float
    gamma: float
    p_background: float

    DOCS: ClassVar[dict[str, str]] = {
        "rho0": "reference density [kg/m^3]; default 1000 (water)",
        "c0": "numerical sound speed [m/s]; default 10 x max(sqrt(2 |g| H), u_ref), H = fluid "
        "height",
        "gamma": "Tait exponent; default 7 (water, Monaghan 1994)",
        "p_background": "background pressure added by the equation of state [Pa]; default 0",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset({"gamma", "p_background"})

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "c0" and value is None:
            return None  # None means: take the derived default
        if name == "gamma":
            number = finite(name, value)
            if number < 1.0:
                raise fail(name, value, "expected gamma >= 1")
            return number
        if name == "p_background":
            return non_negative(name, value)
        return positive(name, value)  # rho0, c0

    @classmethod
    def resolve(cls, given: dict[str, Any], c0: float) -> Fluid:
        """The fluid of `given`; `c0` [m/s] is given's or the scene's derived default."""
        return cls(rho0=given.get("rho0", 1000.0), c0=c0, gamma=given.get("gamma", 7.0),
                   p_background=given.get("p_background", 0.0))


@dataclass(frozen=True)
class Flow:
    """What drives the flow and how fast it goes; c0's default follows from both."""

    gravity: tuple[float, ...]
    u_ref: float

    DOCS: ClassVar[dict[str, str]] = {
        "gravity": "gravity vector [m/s^2]; default (0, -9.81) or (0, -9.81, 0)",
        "u_ref": "speed scale [m/s] (vortex speed, entry speed); default 0",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset()

    @staticmethod
    def default_gravity(dim: int) -> tuple[float, ...]:
        """Gravity along -y [m/s^2]: (0, -9.81) or (0, -9.81, 0)."""
        return (0.0, -9.81) if dim == 2 else (0.0, -9.81, 0.0)

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "u_ref":
            return non_negative(name, value)
        if value is None:
            return None  # None means: take the derived default
        return vector(name, value, dim)  # gravity

    @classmethod
    def resolve(cls, given: dict[str, Any], dim: int) -> Flow:
        gravity = given.get("gravity")
        if gravity is None:
            gravity = cls.default_gravity(dim)
        return cls(gravity=tuple(gravity), u_ref=given.get("u_ref", 0.0))


@dataclass(frozen=True)
class Smoothing:
    """The smoothing kernel W and the smoothing length h = h_over_dx dx; support 2h."""

    kernel: str
    h_over_dx: float

    DOCS: ClassVar[dict[str, str]] = {
        "kernel": "smoothing kernel, 'wendland' (C2, default) or 'cubic' (spline)",
        "h_over_dx": "smoothing length over particle spacing; default 1.5 (Wendland) or 1.3 "
        "(cubic)",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset()

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "kernel":
            return choice(name, value, KERNELS)
        if value is None:
            return None  # None means: take the derived default
        number = positive(name, value)  # h_over_dx
        if not 1.0 <= number <= 3.0:
            raise fail(name, value, "expected 1 <= h_over_dx <= 3")
        return number

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Smoothing:
        kernel = given.get("kernel", "wendland")
        return cls(kernel=kernel, h_over_dx=given.get("h_over_dx") or DEFAULT_H_OVER_DX[kernel])


@dataclass(frozen=True)
class Viscosity:
    """Monaghan (1992) artificial viscosity and laminar viscosity (Morris et al. 1997)."""

    alpha: float
    nu: float

    DOCS: ClassVar[dict[str, str]] = {
        "alpha": "Monaghan artificial viscosity; default 0.02, or 0 when laminar nu > 0",
        "nu": "laminar kinematic viscosity [m^2/s] (Morris et al. 1997); default 0",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset()

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "alpha" and value is None:
            return None  # None means: take the derived default
        return non_negative(name, value)

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Viscosity:
        nu = given.get("nu", 0.0)
        alpha = given.get("alpha")
        if alpha is None:
            alpha = 0.0 if nu > 0 else 0.02
        return cls(alpha=alpha, nu=nu)


@dataclass(frozen=True)
class Density:
    """How the density evolves (continuity or summation), what keeps it and the particles
    smooth (delta-SPH diffusion, particle shifting), and how far it may stray."""

    density_method: str
    delta: float
    shifting: bool
    density_band: float
    # defaulted to the form that ran before delta_method existed: checkpoints written without
    # it still load the same; a new scene's default is DEFAULT_DELTA_METHOD (resolve)
    delta_method: str = "molteni"
    delta_lagged: bool = False  # the same

    DOCS: ClassVar[dict[str, str]] = {
        "density_method": "'continuity' (default) or 'summation'",
        "delta": "delta-SPH coefficient (Molteni & Colagrossi 2009); default 0.1, 0 turns it off",
        "delta_method": "density diffusion form: 'fourtakas' (default: Molteni & Colagrossi "
        "2009's less its hydrostatic part, rho0 [(1 + rho0 g.r_ab / B)^(1/gamma) - 1], as in "
        "Fourtakas et al. 2019, so that water at rest does not diffuse) or 'molteni' (Molteni "
        "& Colagrossi 2009 as published)",
        "delta_lagged": "'verlet-dualsphysics' only: the delta-SPH diffusion of the density rate "
        "from the previous step's densities rho^{n-1} instead of rho^n, so that it damps the "
        "three-level step's odd-even mode instead of feeding it (docs/decisions.md, *The "
        "one-pass float32 fault and delta_lagged*); default False (DualSPHysics's form)",
        "shifting": "particle shifting of Sun et al. (2017) for flows without a free surface: "
        "dr = -CFL Ma (2h)^2 sum_b V_b [1 + 0.2 (W_ab/W(dx))^4] grad W_ab, Ma = u_ref/c0; "
        "default False",
        "density_band": "largest allowed |rho/rho0 - 1| before the run stops; default 0.5",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset({"delta_lagged", "density_band"})

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "density_method":
            return choice(name, value, DENSITY_METHODS)
        if name == "delta_method":
            return choice(name, value, DELTA_METHODS)
        if name in ("delta_lagged", "shifting"):
            return flag(name, value)
        if name == "delta":
            number = non_negative(name, value)
            if number > 1.0:
                raise fail(name, value, "expected 0 <= delta <= 1")
            return number
        number = positive(name, value)  # density_band
        if number >= 1.0:
            raise fail(name, value, "expected 0 < density_band < 1")
        return number

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Density:
        return cls(density_method=given.get("density_method", "continuity"),
                   delta=given.get("delta", 0.1), shifting=given.get("shifting", False),
                   density_band=given.get("density_band", 0.5),
                   delta_method=given.get("delta_method", DEFAULT_DELTA_METHOD),
                   delta_lagged=given.get("delta_lagged", False))

    def refuse_combinations(self, integration: Integration, flow: Flow) -> None:
        """ValueError for a lagged diffusion without a three-level step, or a shift without
        a speed scale."""
        if self.delta_lagged and integration.integrator != "verlet-dualsphysics":
            raise fail("delta_lagged", True,
                       f"integrator {integration.integrator!r} has no previous step's "
                       "densities: delta_lagged needs 'verlet-dualsphysics'")
        if self.shifting and flow.u_ref <= 0:
            raise fail("shifting", True,
                       "particle shifting needs u_ref > 0 (it sets Ma = u_ref/c0)")


@dataclass(frozen=True)
class Integration:
    """The time step: the integrator, the Courant number of the adaptive dt (Monaghan & Kos
    1999) and a settling phase that damps velocities at the start."""

    integrator: str
    cfl: float
    damping_time: float

    DOCS: ClassVar[dict[str, str]] = {
        "integrator": "'verlet' (kick-drift-kick, default), 'predictor-corrector' (SPHysics) or "
        "'verlet-dualsphysics' (the three-level Verlet of DualSPHysics, v^{n+1} = v^{n-1} + 2 "
        "dt a^n with an Euler step every 40: one neighbour pass per step, continuity density, "
        "no bodies, no shifting)",
        "cfl": "Courant number of the Monaghan & Kos (1999) time step; default 0.2",
        "damping_time": "settling phase [s]: for t < damping_time velocities are damped at a "
        "rate 10/damping_time (1 - t/damping_time) that falls to zero; default 0 (off)",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset({"damping_time"})

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "integrator":
            return choice(name, value, INTEGRATORS)
        if name == "cfl":
            number = positive(name, value)
            if number > 1.0:
                raise fail(name, value, "expected 0 < cfl <= 1")
            return number
        return non_negative(name, value)  # damping_time

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Integration:
        return cls(integrator=given.get("integrator", "verlet"), cfl=given.get("cfl", 0.2),
                   damping_time=given.get("damping_time", 0.0))

    def refuse_combinations(self, density: Density, bodies: bool) -> None:
        """ValueError for what 'verlet-dualsphysics' cannot run: summation density, particle
        shifting, or a scene with `bodies`."""
        if self.integrator == "verlet-dualsphysics":
            # its one neighbour pass takes the density rate and the force together, from the
            # density of the step's start: no summation, no shift, no body phases
            if density.density_method != "continuity":
                raise fail("density_method", density.density_method,
                           "integrator 'verlet-dualsphysics' needs 'continuity'")
            if density.shifting:
                raise fail("shifting", True, "integrator 'verlet-dualsphysics' has no shift")
            if bodies:
                raise fail("integrator", self.integrator,
                           "a scene with bodies needs 'verlet' or 'predictor-corrector'")


@dataclass(frozen=True)
class Space:
    """The space the particles live in: its periodic axes, its bounds and what happens to a
    particle that leaves them."""

    periodic: tuple[int, ...]
    domain: tuple[tuple[float, ...], tuple[float, ...]] | None  # None: geometry derives it
    on_leave: str

    DOCS: ClassVar[dict[str, str]] = {
        "periodic": "periodic axes, e.g. (0, 1); default none (needs domain bounds on those "
        "axes)",
        "domain": "domain bounds (lo, hi) [m]; default the particles' bounding box with a "
        "margin",
        "on_leave": "what happens to a particle leaving the domain: 'stop' (default) or 'drop'",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset()

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "periodic":
            return axes(name, value, dim)
        if name == "on_leave":
            return choice(name, value, ON_LEAVE)
        if value is None:
            return None  # None means: take the derived default
        try:  # domain
            lo, hi = value
        except (TypeError, ValueError):
            raise fail(name, value, "expected a pair (lo, hi) of points") from None
        return bounds(name, lo, hi, dim)

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Space:
        return cls(periodic=given.get("periodic", ()), domain=given.get("domain"),
                   on_leave=given.get("on_leave", "stop"))

    def refuse_combinations(self) -> None:
        """ValueError for periodic axes without domain bounds to wrap at."""
        if self.periodic and self.domain is None:
            raise fail("domain", None,
                       f"periodic axes {self.periodic} need domain bounds (lo, hi)")


@dataclass(frozen=True)
class Walls:
    """The tank walls' model: repulsive particles, or layers of boundary particles that
    carry a pressure."""

    # "repulsive" for a checkpoint written without it (what every earlier version ran), so it
    # still loads the same; a new scene's default is DEFAULT_BOUNDARY (resolve)
    boundary: str = "repulsive"
    # None for 'repulsive' walls (they have no slip condition to set), and for the layered
    # walls of a checkpoint without it, what they ran with, 'wall-velocity'
    wall_slip: str | None = None

    DOCS: ClassVar[dict[str, str]] = {
        "boundary": "the tank walls and bodies: 'adami' (default: layers of wall particles as "
        "deep as the kernel's support, whose pressure is extrapolated from the fluid around "
        "them, Adami, Hu & Adams 2012, as in PySPH; bodies made the same way, moved by the "
        "fluid's pressure and viscous forces on them, touching walls and each other through "
        "contact springs; continuity density), 'dbc' (dynamic boundary particles, Crespo et "
        "al. 2007, as in DualSPHysics: the same layers, carrying a density by the continuity "
        "equation and a pressure into the fluid's momentum equation; integrator 'verlet' or "
        "'verlet-dualsphysics', continuity density, no bodies for now) or 'repulsive' (one "
        "layer of Monaghan 2005 repulsive particles, the poster's walls and bodies)",
        "wall_slip": "what the viscous terms (artificial and laminar) of the fluid's pairs with "
        "wall and body particles see: 'wall-velocity' (each particle's own velocity, 0 for a "
        "wall, the rigid velocity for a body's; DualSPHysics's SlipMode 'DBC vel=0') or "
        "'no-slip' (the fluid's velocity around each, Shepard-smoothed, mirrored about its "
        "own: 2 v_w - v~_w, Adami, Hu & Adams 2012 eqs. 22-23, as PySPH's SolidWallNoSlipBC; "
        "boundary='adami' only). Default with 'adami' and 'dbc': 'wall-velocity'; not set "
        "with 'repulsive' (no viscous terms with those walls)",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset()

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "wall_slip":
            if value is None:
                return None  # None means: the boundary model's default
            return choice(name, value, WALL_SLIPS)
        return choice(name, value, BOUNDARIES)

    def __post_init__(self) -> None:
        if self.wall_slip is None and self.boundary in DEFAULT_WALL_SLIP:
            # a record without it (an earlier version's checkpoint) ran 'wall-velocity'
            object.__setattr__(self, "wall_slip", "wall-velocity")

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> Walls:
        boundary = given.get("boundary", DEFAULT_BOUNDARY)
        wall_slip = given.get("wall_slip")
        if wall_slip is None:
            wall_slip = DEFAULT_WALL_SLIP.get(boundary)
        return cls(boundary=boundary, wall_slip=wall_slip)

    def refuse_combinations(self, integration: Integration, density: Density, tanks: bool,
                            bodies: bool) -> None:
        """ValueError for dbc in a scene without `tanks` or with `bodies`, for layered walls
        (of a scene that has them) with an integration or density that does not carry their
        densities; for a wall_slip the boundary model does not define."""
        if self.boundary == "repulsive" and self.wall_slip is not None:
            raise fail("wall_slip", self.wall_slip,
                       "boundary='repulsive' walls take no part in the viscous terms (only "
                       "the Monaghan 2005 normal force): wall_slip needs boundary='adami' "
                       "(or 'dbc', 'wall-velocity' only)")
        if self.boundary == "dbc" and self.wall_slip != "wall-velocity":
            raise fail("wall_slip", self.wall_slip,
                       "boundary='dbc' is 'wall-velocity' only: dynamic boundary particles "
                       "are at rest and enter the viscous terms with velocity 0, which "
                       "DualSPHysics counts as no-slip (its SlipMode 'DBC vel=0'); the "
                       "no-slip velocity of Adami et al. (2012) needs boundary='adami'")
        if self.boundary == "dbc":
            if not tanks:
                raise fail("boundary", "dbc", "the scene has no tank walls to build")
            # the walls' densities are carried by velocity Verlet's density stage or by the
            # three-level step of 'verlet-dualsphysics' (reference/advect.py), not yet by
            # the predictor-corrector's two half steps; no body-wall contact through
            # dynamic boundary particles yet
            if integration.integrator == "predictor-corrector":
                raise fail("integrator", integration.integrator,
                           "boundary='dbc' needs 'verlet' or 'verlet-dualsphysics' for now")
            if density.density_method != "continuity":
                raise fail("density_method", density.density_method,
                           "boundary='dbc' needs 'continuity'")
            if bodies:
                raise fail("boundary", "dbc",
                           "a scene with bodies needs boundary='adami' or 'repulsive' (no "
                           "body-wall contact through dynamic boundary particles yet)")
        # a scene without walls or bodies builds no layers and runs no wall stage, whatever
        # the boundary says
        if self.boundary == "adami" and (tanks or bodies):
            if density.density_method != "continuity":
                raise fail("density_method", density.density_method,
                           "boundary='adami' (the default) needs 'continuity': the walls are "
                           "not in the summed density; summation runs with "
                           "boundary='repulsive'")


@dataclass(frozen=True)
class NeighbourTable:
    """How the neighbour table is built (twinsph/grid.py): the same neighbours whatever the
    values, found faster or slower."""

    cells_per_support: int = 1  # defaulted: checkpoints written without it still load
    table_skin: float = 0.0  # the same; in units of h

    DOCS: ClassVar[dict[str, str]] = {
        "cells_per_support": "cells of the neighbour table per kernel support 2h: 1 (cells of "
        "2h, each particle's neighbours looked for in the 3^d cells around it; default) up to 3 "
        "(cells of 2h/3, a 7^d stencil); 2 gives cells of h, as DualSPHysics's cell mode h. "
        "Smaller cells test fewer candidates outside the support and read more cells "
        "(twinsph/grid.py; on the GPU 22-27% faster in 3D, 5% in 2D, for 46 B a particle more "
        "in the 3D dam break)",
        "table_skin": "the neighbour table's skin, in units of h: cells of (2h + s)/n, and the "
        "table is kept from step to step while no particle has moved more than s/2 since it "
        "was built (a Verlet list's rule; twinsph/grid.py); 0 (default) rebuilds it every "
        "step. Up to 0.3. The same neighbours either way; on the GPU it saves the sort of most "
        "steps: in the 2D one-pass dam break at 0.2, 0.83 -> 0.58 ns per particle-step; in 3D "
        "the wider cells cost about what it saves",
    }
    ADVANCED: ClassVar[frozenset[str]] = frozenset({"cells_per_support", "table_skin"})

    @staticmethod
    def check(name: str, value: Any, dim: int) -> Any:
        if name == "cells_per_support":
            if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
                    or not 1 <= value <= MAX_CELLS_PER_SUPPORT):
                raise fail(name, value, f"expected an integer 1 to {MAX_CELLS_PER_SUPPORT}")
            return int(value)
        number = non_negative(name, value)  # table_skin
        if number > MAX_TABLE_SKIN:
            raise fail(name, value, f"expected 0 <= table_skin <= {MAX_TABLE_SKIN} (h)")
        return number

    @classmethod
    def resolve(cls, given: dict[str, Any]) -> NeighbourTable:
        return cls(cells_per_support=given.get("cells_per_support", 1),
                   table_skin=given.get("table_skin", 0.0))


#: The groups, each under the name `Parameters` holds it by, in the order of `PARAMETER_DOCS`.
GROUPS: dict[str, type] = {
    "fluid": Fluid,
    "flow": Flow,
    "smoothing": Smoothing,
    "viscosity": Viscosity,
    "density": Density,
    "integration": Integration,
    "space": Space,
    "walls": Walls,
    "neighbour_table": NeighbourTable,
}
#: Every scheme parameter, its default and where the default comes from, group by group.
PARAMETER_DOCS: dict[str, str] = {
    name: doc for group in GROUPS.values() for name, doc in group.DOCS.items()
}
#: The parameters that tune a detail most scenes leave alone (documented apart).
ADVANCED: frozenset[str] = frozenset().union(*(group.ADVANCED for group in GROUPS.values()))
#: Which group holds each parameter: {name: the group's name in `GROUPS`}.
OWNER: dict[str, str] = {name: attr for attr, group in GROUPS.items() for name in group.DOCS}


def check_parameter(name: str, value: Any, dim: int) -> Any:
    """`value` of parameter `name` (one of `PARAMETER_DOCS`) in a `dim`-D scene, checked by
    its group: returned as the scene keeps it, or ValueError naming the field and the value."""
    return GROUPS[OWNER[name]].check(name, value, dim)


def _with_flat_names(cls: type) -> type:
    """Give `cls` a read-only property for every flat name, reading the group that holds it
    (`params.cfl` reads `params.integration.cfl`)."""
    for attr, group in GROUPS.items():
        for name, doc in group.DOCS.items():
            setattr(cls, name, property(attrgetter(f"{attr}.{name}"), doc=doc))
    return cls


@_with_flat_names
@dataclass(frozen=True)
class Parameters:
    """The resolved scheme parameters (SI units): the resolution, and one instance of each
    group of `GROUPS`; `derived` says which came from the scene. Every name of
    `PARAMETER_DOCS` is also a read-only attribute (`params.cfl`, from `params.integration`).
    """

    dim: int
    dx: float
    h: float  # the smoothing length h_over_dx dx [m]
    derived: dict[str, str]
    fluid: Fluid
    flow: Flow
    smoothing: Smoothing
    viscosity: Viscosity
    density: Density
    integration: Integration
    space: Space
    walls: Walls
    neighbour_table: NeighbourTable

    #: The flat names of a record, in the order run.json and checkpoints have always listed
    #: them (those added later at the end), so that old and new records compare line by line.
    RECORD_NAMES: ClassVar[tuple[str, ...]] = (
        "dim", "dx", "rho0", "u_ref", "c0", "gamma", "p_background", "kernel", "h_over_dx",
        "h", "alpha", "nu", "density_method", "delta", "integrator", "gravity", "cfl",
        "periodic", "domain", "on_leave", "density_band", "damping_time", "shifting",
        "derived", "delta_method", "delta_lagged", "boundary", "cells_per_support",
        "table_skin", "wall_slip",
    )

    @classmethod
    def from_flat(cls, **values: Any) -> Parameters:
        """The parameters of a flat record (`as_flat`, as a checkpoint holds it). A name
        missing raises TypeError, but for those the groups default (delta_method,
        delta_lagged, boundary, cells_per_support, table_skin, wall_slip: checkpoints of earlier
        versions lack them); so does a name that is not in `RECORD_NAMES`."""
        groups = {attr: group(**{name: values.pop(name) for name in group.DOCS if name in values})
                  for attr, group in GROUPS.items()}
        return cls(**values, **groups)

    def as_flat(self) -> dict[str, Any]:
        """{name: value} for every name of `RECORD_NAMES`, in that order."""
        return {name: getattr(self, name) for name in self.RECORD_NAMES}

    @property
    def skin(self) -> float:
        """The neighbour table's skin [m] (table_skin h; twinsph/grid.py)."""
        return self.table_skin * self.h

    def damping_rate(self, t: float) -> float:
        """Settling damping rate zeta(t) = 10/T (1 - t/T) for t < T = damping_time [1/s]."""
        if t >= self.damping_time:
            return 0.0
        return 10.0 / self.damping_time * (1.0 - t / self.damping_time)

    @property
    def B(self) -> float:
        """Tait stiffness B = c0^2 rho0 / gamma (docs/theory.md section 2)."""
        return self.c0**2 * self.rho0 / self.gamma

    @property
    def support(self) -> float:
        """Kernel support radius 2h: both kernels reach zero at q = r/h = 2."""
        return 2.0 * self.h

    def as_dict(self) -> dict[str, Any]:
        """run.json's record: every name of `RECORD_NAMES` but `derived`, then B and
        `derived_defaults` (which defaults came from the scene, and how)."""
        out = self.as_flat()
        del out["derived"]
        out["B"] = self.B
        out["derived_defaults"] = dict(self.derived)
        return out
