"""The reference backend: the serial Numba stages behind the interface the driver calls.

Float64 only. The stage methods keep the poster's names; each calls one Numba function of
its own module. State lives in `self.particles` and `self.bodies` (host NumPy arrays).
"""

from __future__ import annotations

import math

import numpy as np

from ..faults import MOVED_TOO_FAR, NO_FAULT
from ..gauges import GaugeParticles
from ..grid import keeps_table, rebuilds_early
from ..particles import Bodies, Particles
from ..plan import StagePlan
from ..scene import Parameters
from . import advect as advect_module
from .advect import PHASES, fluid_time_step, time_step
from .arrays import DensityRates, ForceRates, PairState, SurfaceFrames, Table
from .body import BodyFrames, BodyLoads, BodyMotion, BodyParticles, body_time_step, move_body
from .density import compute_density_pressure, tait_pressures
from .force import compute_force
from .periodic import wrap_into_box
from .physics import make_physics
from .surface import surface_of_backend
from .table import build_table, largest_displacement, make_grid, n_cells, table_pairs
from .watch import drop_outside, first_fault


class ReferenceBackend:
    name = "reference"
    device = "CPU, one thread (Numba)"
    read_interval = 1  # the host owns the state: it can look at every step
    fault_time_step_calls = None  # a fault is known in the step it happens in
    fault_place = ""  # one process: nothing to add to a fault's message
    # the Numba functions of the per-particle stages; the multi-core backend (twinsph.cpu)
    # puts its loops over the same per-particle functions here
    density_stage = staticmethod(compute_density_pressure)
    force_stage = staticmethod(compute_force)
    advect_stage = staticmethod(advect_module.advect)
    pressure_stage = staticmethod(tait_pressures)

    def __init__(self, particles: Particles, bodies: Bodies, params: Parameters,
                 plan: StagePlan, domain, precision: str | None = None) -> None:
        if precision not in (None, "float64"):
            raise ValueError(
                f"precision={precision!r} is not valid for the reference backend: "
                "it runs float64 only (use backend='gpu' for float32)"
            )
        self.precision = "float64"
        self.params = params
        self.plan = plan
        self.particles = particles.copy()
        self.bodies = bodies.copy()
        lo, hi = domain
        self.grid = make_grid(lo, hi, params.support, params.periodic, params.cells_per_support,
                              params.skin)
        # the blow-up sentinel (faults.py MOVED_TOO_FAR): one cell of the support, whatever
        # cells_per_support, so that the table's cell size does not change where a run stops
        self.largest_move = float(self.grid.cell_size.min()) * params.cells_per_support
        self.phys = make_physics(params, plan.has_walls, plan.has_bodies)
        n, dim = self.particles.n, self.particles.dim
        self.head = np.full(n_cells(self.grid), -1, np.int64)
        self.next_in_cell = np.full(n, -1, np.int64)
        self.cell_of = np.full(n, -1, np.int64)
        # with a table skin: the positions at the last build, and how many builds there were
        self.x_built = self.particles.x.copy() if params.skin > 0 else None
        self.table_builds = 0
        self.moved = (0.0, 0.0)  # the last two displacements measured since the build [m]
        self.drho = np.zeros(n)
        self.acc = np.zeros((n, dim))
        self.contact_acc = np.zeros((n, dim))
        self.visc_max = np.zeros(n)
        self.n_fluid_neighbours = np.zeros(n, np.int64)
        self.shift = np.zeros((n, dim) if self.phys.use_shifting else (1, dim))
        # wall_slip 'no-slip': the velocity the viscous terms see of each wall and body
        # particle, rewritten by every evaluation's wall-pressure stage before the force
        self.v_visc = np.zeros((n, dim) if self.phys.no_slip else (1, dim))
        # the step's start (predictor-corrector) or the previous step (verlet-dualsphysics):
        # the initial state until a step writes them (delta_lagged reads rho_start at once)
        self.x_start = self.particles.x.copy()
        self.v_start = self.particles.v.copy()
        self.rho_start = self.particles.rho.copy()
        nb = self.bodies.n
        self.body_start = (np.zeros((nb, dim)), np.zeros((nb, dim)), np.zeros(nb),
                           np.zeros((nb, 4)), np.zeros((nb, 3)))
        self.lost = 0
        self.fault = (NO_FAULT, -1)
        # original index of the particle in each storage slot: the identity here, always
        # (the multi-core backend, cpu/backend.py, reorders the particles by cell); faults
        # name this index
        self.rank = np.arange(n, dtype=np.int64)

    # ------------------------------------------------------------------ stages
    def build_table(self) -> None:
        """The cell table of the positions as they stand, or, with a table skin, the last
        one while it still lists every pair (`table_is_kept`)."""
        if self.table_is_kept():
            return
        self.rebuild_table()
        self.table_builds += 1
        if self.x_built is not None:
            self.x_built[...] = self.particles.x
            self.moved = (0.0, 0.0)

    def table_is_kept(self) -> bool:
        """Whether the table built last still lists every pair inside the support: it was
        built with a skin, the trend of the moves does not call for a rebuild now
        (twinsph/grid.py rebuilds_early), and no particle has moved more than half the skin
        since, nor left the grid (keeps_table)."""
        if self.x_built is None or self.table_builds == 0:
            return False
        last, before = self.moved
        if rebuilds_early(last, before, self.params.skin):
            return False
        pt = self.particles
        moved = largest_displacement(pt.x, self.x_built, pt.kind, self.grid)
        if not keeps_table(moved, self.params.skin):
            return False
        self.moved = (moved, last)
        return True

    def rebuild_table(self) -> None:
        """Hash every particle into the lists (wrapped into the box on periodic axes first;
        with on_leave='drop', those outside the grid are dropped)."""
        pt = self.particles
        if self.grid.periodic.any():
            wrap_into_box(pt.x, self.grid.periodic, self.grid.lo, self.grid.box_length)
        outside = build_table(pt.x, pt.kind, self.grid, self.head, self.next_in_cell,
                              self.cell_of)
        if outside and self.params.on_leave == "drop":
            self.lost += drop_outside(pt.x, pt.v, pt.kind, self.cell_of)

    # the arrays of the pair stages, grouped (reference/arrays.py)
    def pair_state(self) -> PairState:
        pt = self.particles
        return PairState(pt.x, pt.v, pt.rho, pt.p, pt.m, pt.kind, pt.body_id, self.rho_start,
                         self.body_accelerations(), self.v_visc)

    def body_accelerations(self) -> np.ndarray:
        """(nb, d) each body's acceleration (F + F_contact)/M + g from its last summed loads
        [m/s^2], 0 for a fixed body; (1, d) zeros with no body."""
        bd = self.bodies
        if bd.n == 0:
            return np.zeros((1, self.particles.dim))
        acc = (bd.force + bd.contact_force) / bd.mass[:, None] + self.phys.gravity
        acc[bd.fixed] = 0.0
        return acc

    def surface_frames(self) -> SurfaceFrames:
        pt = self.particles
        return SurfaceFrames(pt.normal, pt.tangent1, pt.tangent2, pt.spacing, pt.curved)

    def table(self) -> Table:
        return Table(self.grid, self.head, self.next_in_cell, self.cell_of)

    def compute_density_pressure(self, density_step: float = 0.0) -> None:
        # rho_new: the summed densities, written over rho once every sum is done
        rho_new = np.empty(self.particles.n) if self.phys.summation else self.particles.rho
        rates = DensityRates(self.drho, rho_new, self.n_fluid_neighbours, self.shift)
        self.density_stage(self.pair_state(), self.table(), self.phys, density_step, rates)

    def compute_force(self) -> None:
        rates = ForceRates(self.acc, self.contact_acc, self.visc_max, self.drho,
                           self.n_fluid_neighbours)
        self.force_stage(self.pair_state(), self.surface_frames(), self.table(), self.phys,
                         rates)

    def compute_rates(self) -> None:
        """The density rate and the force at the same positions, from the pressure of the
        density as it stands (integrator 'verlet-dualsphysics'): the Tait pressure, then the
        force stage, which with phys.one_pass also sums the continuity rate and counts the
        fluid neighbours in its walk (as the GPU's force kernel compiled with ONE_PASS)."""
        self.pressure_stage(self.pair_state(), self.table(), self.phys)
        self.compute_force()

    def advect(self, phase: str, dt: float, t: float = 0.0) -> None:
        """One integrator phase of the fluid at simulated time t (for the settling damping)."""
        pt = self.particles
        damping = 1.0
        if t < self.params.damping_time and phase in ("kick", "correct", "verlet-step",
                                                       "verlet-euler"):
            share = 0.5 if phase == "kick" else 1.0
            damping = math.exp(-self.params.damping_rate(t) * share * dt)
        motion = advect_module.Motion(pt.x, pt.v, pt.rho, self.acc, self.drho, self.shift,
                                      pt.kind)
        start = advect_module.StepStart(self.x_start, self.v_start, self.rho_start)
        first_far = self.advect_stage(PHASES[phase], dt, damping, self.largest_move, motion,
                                      start, self.rank, self.phys)
        if first_far >= 0 and self.fault[0] == NO_FAULT:
            self.fault = (MOVED_TOO_FAR, int(first_far))

    def move_body(self, phase: str, dt: float) -> None:
        pt, bd = self.particles, self.bodies
        particles = BodyParticles(pt.x, pt.v, pt.m, self.acc, self.contact_acc, pt.kind,
                                  pt.body_id, pt.normal, pt.tangent1, pt.tangent2)
        frames = BodyFrames(bd.offset, bd.offset_normal, bd.offset_tangent1,
                            bd.offset_tangent2)
        move_body(PHASES[phase], dt, particles, self.body_motion(), frames, self.body_loads(),
                  self.phys.gravity, self.body_start)

    def body_motion(self) -> BodyMotion:
        bd = self.bodies
        return BodyMotion(bd.mass, bd.inertia, bd.center, bd.velocity, bd.angle, bd.quaternion,
                          bd.omega, bd.fixed)

    def body_loads(self) -> BodyLoads:
        bd = self.bodies
        return BodyLoads(bd.force, bd.torque, bd.contact_force, bd.contact_torque)

    def find_surface(self) -> np.ndarray:
        """Free-surface flags (N,) int8 (Marrone et al. 2010; reference/surface.py), in the
        order of the particles as stored (the multi-core backend puts them in scene order)."""
        return surface_of_backend(self)

    # ------------------------------------------------------------------ the driver's view
    def step_graph(self) -> None:
        """No step graph on the CPU: the host runs every step."""
        return None

    def clock(self, t: float) -> float:
        """The simulated-time handle the driver advances (a host float here)."""
        return float(t)

    def time_step(self) -> float:
        dt_f, dt_cv = fluid_time_step(self.acc, self.visc_max, self.particles.kind, self.phys)
        dt_body = np.inf
        if self.plan.has_bodies:
            bd = self.bodies
            dt_body = body_time_step(self.body_motion(), self.body_loads(), self.phys.gravity,
                                     bd.radius, self.phys.h)
        return time_step(dt_f, dt_cv, dt_body, self.phys)

    def check(self) -> tuple[int, int]:
        """(code, particle) of the step's fault, or (NO_FAULT, -1). Among several faults of
        one step, the lowest particle index, then the lowest code: the GPU's rule."""
        pt = self.particles
        code, slot = first_fault(pt.x, pt.v, pt.rho, pt.kind, self.cell_of,
                                 self.params.rho0, self.params.density_band, self.rank)
        faults = [(int(self.rank[slot]), code)] if code != NO_FAULT else []
        if self.fault[0] != NO_FAULT:
            faults.append((self.fault[1], self.fault[0]))
        if faults:
            particle, code = min(faults)
            self.fault = (int(code), int(particle))
        return self.fault

    def state(self) -> tuple[Particles, Bodies]:
        """Copies of the particles and bodies (host arrays)."""
        return self.particles.copy(), self.bodies.copy()

    def bodies_state(self) -> Bodies:
        return self.bodies.copy()

    def gauge_particles(self) -> GaugeParticles:
        particles, _ = self.state()  # in scene order: under ranks, gathered from them all
        return GaugeParticles(particles.x, particles.v, particles.p, particles.rho,
                              particles.m, particles.kind)

    def front_position(self) -> float:
        """Surge front: the largest x among fluid particles with at least 3 fluid neighbours
        inside the support (lone spray does not count); NaN if there is none."""
        pt = self.particles
        held = (pt.kind == 0) & (self.n_fluid_neighbours >= 3)
        return float(pt.x[held, 0].max()) if held.any() else float("nan")

    def fluid_neighbour_counts(self) -> np.ndarray:
        return self.n_fluid_neighbours.copy()

    def derivatives(self) -> dict[str, np.ndarray]:
        """The last evaluation's rates (for tests and cross-backend comparison)."""
        return {"drho": self.drho.copy(), "acc": self.acc.copy(),
                "contact_acc": self.contact_acc.copy(), "visc_max": self.visc_max.copy()}

    #: what a checkpoint carries: the last evaluation's rates and neighbour counts, the shift
    RESTART_FIELDS = ("drho", "acc", "contact_acc", "visc_max", "shift", "n_fluid_neighbours")

    def _restart_fields(self) -> tuple[str, ...]:
        """RESTART_FIELDS, and v^{n-1}, rho^{n-1} for 'verlet-dualsphysics'."""
        return self.RESTART_FIELDS + (("v_start", "rho_start") if self.plan.one_pass else ())

    def restart_state(self) -> dict[str, np.ndarray]:
        """What a checkpoint needs beyond the particles and bodies to continue the run
        bit-identically (`_restart_fields`) and the lost count; with a table skin, the
        positions the table was built from (x_built), so that the restart lists the
        particles under the same cells, and the last two displacements (table_moved)."""
        out = {name: getattr(self, name).copy() for name in self._restart_fields()}
        out["lost"] = np.array(self.lost)
        if self.x_built is not None:
            out["x_built"] = self.x_built.copy()
            out["table_moved"] = np.array(self.moved)
        return out

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        """Load `restart_state()` arrays back (after construction from the saved particles)."""
        if self.x_built is not None and "x_built" in saved:
            # the table of the positions it was built from, then the positions of now
            now = self.particles.x.copy()
            self.particles.x[...] = saved["x_built"]
            self.build_table()
            self.particles.x[...] = now
            self.moved = tuple(float(m) for m in saved["table_moved"])
        else:
            self.build_table()  # the table and cell_of of the saved positions
        for name in self._restart_fields():
            if name not in saved:
                raise ValueError(f"checkpoint has no field {name!r}: it was not written by "
                                 f"a {self.params.integrator!r} run")
            target = getattr(self, name)
            if saved[name].shape != target.shape:
                raise ValueError(f"checkpoint field {name!r} has shape {saved[name].shape}, "
                                 f"expected {target.shape}")
            target[...] = saved[name]
        self.lost = int(saved["lost"])

    def neighbour_pairs(self) -> np.ndarray:
        """(P, 2) ordered pairs within the support, found through the table."""
        pt = self.particles
        return table_pairs(pt.x, self.grid, self.head, self.next_in_cell, self.cell_of)
