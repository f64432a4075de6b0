"""The stage plan: which stages and terms a scene runs, built once before the time loop.

A scene with no body runs no `move_body` and no reaction sums; with no walls, no wall force;
with zero gravity, no gravity term. Both backends take their switches from the plan (the
reference as Numba flags, the GPU as compile-time defines), so the plan is what runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .particles import BODY, WALL, Particles
from .scene import VERLET_EULER_EVERY, Parameters

STAGES = ("build_table", "compute_density_pressure", "compute_force", "advect", "move_body")
#: integrator 'verlet-dualsphysics': the density rate and the force in one neighbour pass
ONE_PASS_STAGES = ("build_table", "compute_rates", "advect")


@dataclass(frozen=True)
class StagePlan:
    dim: int
    integrator: str
    density_method: str
    has_walls: bool
    has_bodies: bool
    terms: dict[str, list[str]] = field(default_factory=dict)
    #: boundary 'dbc': the walls carry a density and a pressure (no Monaghan wall force)
    dbc: bool = False
    #: boundary 'adami': the walls' pressure extrapolated from the fluid (no wall force)
    adami: bool = False
    #: boundary 'adami' with bodies: their particles' pressure extrapolated as a wall's
    pressure_bodies: bool = False
    #: boundary 'adami', wall_slip 'no-slip': the walls' and bodies' no-slip velocity in the
    #: fluid's viscous terms (Adami et al. 2012, eqs. 22-23)
    no_slip: bool = False

    @property
    def pressure_walls(self) -> bool:
        """Whether the walls carry pressure ('dbc' or 'adami') rather than a force."""
        return self.dbc or self.adami

    @property
    def has_frames(self) -> bool:
        """Whether some particle needs a surface frame: the Monaghan (2005) force of walls
        or bodies (not those that carry pressure)."""
        return ((self.has_bodies and not self.pressure_bodies)
                or (self.has_walls and not self.pressure_walls))

    @property
    def stages(self) -> tuple[str, ...]:
        if self.one_pass:
            return ONE_PASS_STAGES
        return tuple(s for s in STAGES if s != "move_body" or self.has_bodies)

    @property
    def one_pass(self) -> bool:
        """Density rate and force from one neighbour pass (integrator 'verlet-dualsphysics')."""
        return self.integrator == "verlet-dualsphysics"

    @property
    def evaluations_per_step(self) -> int:
        return 2 if self.integrator == "predictor-corrector" else 1

    def as_dict(self) -> dict:
        return {
            "stages": list(self.stages),
            "terms": {k: list(v) for k, v in self.terms.items()},
            "integrator": self.integrator,
            "force_evaluations_per_step": self.evaluations_per_step,
        }

    def describe(self) -> str:
        lines = [f"stage plan ({self.dim}D, {self.integrator}, "
                 f"{self.evaluations_per_step} force evaluation(s) per step):"]
        for stage in self.stages:
            terms = self.terms.get(stage, [])
            lines.append(f"  {stage}: " + (", ".join(terms) if terms else "-"))
        return "\n".join(lines)


def make_plan(params: Parameters, particles: Particles) -> StagePlan:
    has_walls = particles.count(WALL) > 0
    has_bodies = particles.count(BODY) > 0
    density_terms = [f"density by {params.density_method}"]
    if params.density_method == "continuity" and params.delta > 0:
        if params.delta_method == "fourtakas":
            density_terms.append(f"delta-SPH less its hydrostatic part (Fourtakas et al. 2019, "
                                 f"delta={params.delta})")
        else:
            density_terms.append(f"delta-SPH (Molteni & Colagrossi 2009, delta={params.delta})")
        if params.delta_lagged:
            density_terms.append("its diffusion from the previous step's densities (delta_lagged)")
    dbc = has_walls and params.boundary == "dbc"
    if dbc:
        density_terms.append("dynamic boundary particles' densities by continuity "
                             "(Crespo et al. 2007), no lower than rho0")
    adami = has_walls and params.boundary == "adami"
    density_terms.append("Tait pressure")
    if adami:
        density_terms.append("the walls' pressure extrapolated from the fluid (Adami et al. "
                             "2012), no lower than p_background")
    pressure_bodies = has_bodies and params.boundary == "adami"
    no_slip = (adami or pressure_bodies) and params.wall_slip == "no-slip"
    if params.shifting:
        density_terms.append("particle shifting vector (Sun et al. 2017)")
    force_terms = ["pressure gradient (symmetric)"]
    if params.alpha > 0:
        force_terms.append(f"artificial viscosity (Monaghan 1992, alpha={params.alpha})")
    if params.nu > 0:
        force_terms.append(f"laminar viscosity (Morris et al. 1997, nu={params.nu})")
    if dbc:
        force_terms.append("dynamic boundary particles' pressure (Crespo et al. 2007)")
    elif adami:
        force_terms.append("the walls' extrapolated pressure (Adami et al. 2012)")
    elif has_walls:
        force_terms.append("wall repulsion (Monaghan 2005)")
    if pressure_bodies:
        density_terms.append("the body particles' pressure extrapolated from the fluid with "
                             "the body's acceleration (Adami et al. 2012)")
        force_terms.append("the bodies' extrapolated pressure, and its reaction on them")
        force_terms.append("body contact springs (Cundall & Strack 1979)")
    elif has_bodies:
        force_terms.append("body repulsion and reaction (Monaghan 2005)")
        if has_walls:
            force_terms.append("body-wall contact")
    if no_slip:
        density_terms.append("the walls' and bodies' no-slip velocity 2 v_w - v~_w (Adami "
                             "et al. 2012, eqs. 22-23)")
        force_terms.append("the viscous terms with walls and bodies at their no-slip velocity")
    if any(g != 0.0 for g in params.gravity):
        force_terms.append("gravity")
    table_terms = ["cell hash", "linked lists / sort by hash"]
    if params.periodic:
        table_terms.append(f"periodic axes {list(params.periodic)} (minimum image)")
    terms = {
        "build_table": table_terms,
        "compute_density_pressure": density_terms,
        "compute_force": force_terms,
        "advect": [params.integrator, "Monaghan & Kos (1999) adaptive time step"],
    }
    if has_bodies:
        terms["move_body"] = ["force and torque sums", "rigid update"]
    if params.integrator == "verlet-dualsphysics":
        rate_terms = [t for t in density_terms if t != "Tait pressure"]
        # the pressure first, then both sums in one walk over the neighbours
        terms["compute_rates"] = (["Tait pressure", "one neighbour pass: " + rate_terms[0]]
                                  + rate_terms[1:] + force_terms)
        del terms["compute_density_pressure"], terms["compute_force"]
        terms["advect"] = [f"verlet-dualsphysics (Euler step every {VERLET_EULER_EVERY})",
                           "Monaghan & Kos (1999) adaptive time step"]
    return StagePlan(params.dim, params.integrator, params.density_method, has_walls,
                     has_bodies, terms, dbc, adami, pressure_bodies, no_slip)
