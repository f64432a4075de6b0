"""The GPU backend: the CuPy/CUDA stages behind the interface the driver calls.

The mirror of reference/backend.py, stage by stage: the same method names, each launching
the kernels of its own module (table.cu, density.cu, force.cu, advect.cu, body.cu). The
state stays on the device for the whole run, in cell-sorted order (see gpu/state.py);
dt and the clock are () float64 device arrays, so a step never waits for the host, and
the driver reads them back every `read_interval` steps. Float32 or float64 particle state;
the clock, dt and the rigid bodies are float64 in both.
"""

from __future__ import annotations

import numpy as np

from ..faults import NO_FAULT
from ..gauges import GaugeParticles
from ..grid import keeps_table, make_grid, n_cells, rebuilds_early
from ..particles import FLUID, Bodies, Particles
from ..plan import StagePlan
from ..scene import Parameters
from . import advect as advect_module
from . import body as body_module
from . import density as density_module
from . import force as force_module
from . import table as table_module
from .layout import (
    boundary_rows,
    check_device_memory,
    first_boundary_id,
    gather_mode,
    kind_masses,
    particle_fields,
)
from .modules import StageKernels, scene_config
from .physics import as_device_bytes, pack_grid, pack_physics
from .state import DeviceParticles

PRECISIONS = {"float32": np.float32, "float64": np.float64}
NO_FAULT_KEY = np.iinfo(np.uint64).max
FAULT_CODES = 8  # sph.cuh FAULT_CODES


def device_name() -> str:
    import cupy

    props = cupy.cuda.runtime.getDeviceProperties(cupy.cuda.Device().id)
    name = props["name"]
    return name.decode() if isinstance(name, bytes) else str(name)


class GpuBackend:
    name = "gpu"
    read_interval = 50  # steps between host reads of the clock and the fault record
    fault_time_step_calls = None  # set by `check` when it finds a fault
    fault_place = ""  # one process: nothing to add to a fault's message

    def __init__(self, particles: Particles, bodies: Bodies, params: Parameters,
                 plan: StagePlan, domain, precision: str | None = None,
                 cuda_graphs: bool = False) -> None:
        import cupy

        self.cuda_graphs = bool(cuda_graphs)
        precision = "float32" if precision is None else precision
        if precision not in PRECISIONS:
            raise ValueError(
                f"precision={precision!r} is not valid for the gpu backend: expected "
                "'float32' (default) or 'float64'"
            )
        self.precision = precision
        self.real = PRECISIONS[precision]
        self.params = params
        self.plan = plan
        self.device = device_name()
        lo, hi = domain
        self.grid = make_grid(lo, hi, params.support, params.periodic, params.cells_per_support,
                              params.skin)
        cells = n_cells(self.grid)
        if cells >= 2**31 - 1:
            raise MemoryError(
                f"the domain needs {cells} cells of {self.grid.cell_size.tolist()} m: more than "
                "the 2^31 a cell hash holds; use a smaller domain"
            )
        self.kind_masses = kind_masses(particles)
        frames_by_id = first_boundary_id(particles.kind) is not None
        self.fields = particle_fields(
            particles.dim, self.real, plan.has_frames, plan.has_bodies,
            params.integrator, params.shifting, params.density_method == "summation",
            uniform_mass=self.kind_masses is not None, frames_by_id=frames_by_id,
            table_skin=params.skin > 0, no_slip=plan.no_slip)
        self.gather = gather_mode(particles.n)
        self.memory_needed = check_device_memory(
            particles.n, len(boundary_rows(particles.kind)), cells, self.fields, self.gather,
            self.device)
        self.host_particles = particles.copy()
        config = scene_config(params, plan, precision, self.kind_masses is not None,
                              frames_by_id)
        self.kernels = {stage: StageKernels(stage, config)
                        for stage in ("table", "density", "force", "advect")}
        if plan.has_bodies:
            self.kernels["body"] = StageKernels("body", config)
        self.phys_buffer = as_device_bytes(
            pack_physics(params, self.grid.box_length, self.real, self.kind_masses))
        self.grid_buffer = as_device_bytes(pack_grid(self.grid))
        self.particles = DeviceParticles(particles, self.fields, cells, self.real, self.gather)
        self.rigid = (body_module.DeviceBodies(particles, bodies, params.gravity, self.real)
                      if plan.has_bodies else None)
        self.host_bodies = bodies.copy()
        # [pending, first, time_step calls, calls at the first fault] (sph.cuh FAULT_*)
        self.fault = cupy.asarray(np.array([NO_FAULT_KEY, NO_FAULT_KEY, 0, NO_FAULT_KEY],
                                           np.uint64))
        self.fault_time_step_calls: int | None = None
        self.lost_count = cupy.zeros(1, cupy.int32)
        # the table skin (reference/backend.py): builds, the last two displacements measured
        # since the build [m], and tables kept on trust that had to be built after all
        self.table_builds = 0
        self.moved = (0.0, 0.0)
        self.table_redos = 0
        self._largest2 = cupy.zeros(1, cupy.uint64)  # table.cu largest_displacement
        self._moved_word = cupy.cuda.alloc_pinned_memory(8)  # its copy on the host
        self._moved_ready = cupy.cuda.Event()
        self._on_trust = False
        n_blocks = advect_module.MAX_REDUCE_BLOCKS
        self.block_acc2 = cupy.zeros(n_blocks, cupy.float64)
        self.block_visc = cupy.zeros(n_blocks, cupy.float64)
        # one cell of the support whatever cells_per_support (reference/backend.py)
        self.largest_move = float(self.grid.cell_size.min()) * params.cells_per_support
        self._zero = cupy.zeros((), cupy.float64)
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile now the CuPy element-wise kernels the driver's scalar arithmetic uses
        (clock + dt, 0.5 * dt, a host float as a device scalar)."""
        import cupy

        one = cupy.full((), 1.0, cupy.float64)
        _ = one + self._zero
        _ = 0.5 * one
        cupy.zeros(2, cupy.int64).sort()

    # ------------------------------------------------------------------ helpers
    def _scalar(self, value):
        """A () float64 device array for a host float or a device scalar (no host wait)."""
        import cupy

        if isinstance(value, cupy.ndarray):
            if value.dtype != cupy.float64:
                value = value.astype(cupy.float64)
            return value
        value = float(value)
        if value == 0.0:
            return self._zero
        return cupy.full((), value, cupy.float64)

    # ------------------------------------------------------------------ stages
    def build_table(self) -> None:
        """The cell table of the positions as they stand, or, with a table skin, the last
        one while it still lists every pair (reference/backend.py table_is_kept; the watch
        runs either way). The measure of the moves is queued on the device; under the
        one-pass integrator the host does not wait for it: the table is kept on trust and
        the pass queued, and `_check_kept_table`, before anything reads the pass, builds
        the table and runs the pass again if the measure says so. Velocity Verlet's
        evaluation advances the density, so it cannot run twice: it waits for the measure
        instead, and so, for now, does the predictor-corrector's (whose could run twice)."""
        if self._may_keep_table():
            self._measure_displacement()
            if self.plan.one_pass:
                self._on_trust = True  # the watch waits for the check: a particle that has
                return  # left the grid is dropped by the rebuild, not reported as a fault
            if self._measured_keeps():
                self._watch()
                return
        self.rebuild_table()

    def table_is_kept(self) -> bool:
        """reference/backend.py table_is_kept, waiting for the device's measure."""
        if not self._may_keep_table():
            return False
        self._measure_displacement()
        return self._measured_keeps()

    def _may_keep_table(self) -> bool:
        """A table built with a skin whose moves' trend does not call for a rebuild now
        (twinsph/grid.py rebuilds_early)."""
        return (self.particles.has("x_built") and self.table_builds > 0
                and not rebuilds_early(*self.moved, self.params.skin))

    def _measure_displacement(self) -> None:
        table_module.measure_displacement(self.kernels["table"], self.particles,
                                          self.grid_buffer, self._largest2, self._moved_word)
        self._moved_ready.record()

    def _measured_keeps(self) -> bool:
        """Wait for the queued measure; whether it keeps the table (twinsph/grid.py
        keeps_table), noted in `moved` if so."""
        self._moved_ready.synchronize()
        moved = table_module.displacement_in(self._moved_word)
        if not keeps_table(moved, self.params.skin):
            return False
        self.moved = (moved, self.moved[0])
        return True

    def _check_kept_table(self) -> None:
        """The check of a table kept on trust (`build_table`), before the pass is read and
        before time_step commits the step's faults: the watch if the measure keeps the
        table; else the table built (with its watch) and the pass run again, which
        rewrites every rate and pressure the first one wrote from the same state."""
        if not self._on_trust:
            return
        self._on_trust = False
        if self._measured_keeps():
            self._watch()
            return
        self.table_redos += 1
        self.rebuild_table()
        self.compute_rates()

    def _watch(self) -> None:
        table_module.watch(self.kernels["table"], self.particles, self.phys_buffer,
                           self.grid_buffer, self.fault)

    def rebuild_table(self) -> None:
        """Hash, sort and gather the particles into a new table (gpu/table.py build_table;
        reference/backend.py rebuild_table)."""
        table_module.build_table(self.kernels["table"], self.particles, self.grid_buffer,
                                 self.phys_buffer, self.lost_count, self.fault,
                                 self.params.on_leave == "drop")
        self.table_builds += 1
        self.moved = (0.0, 0.0)

    def compute_density_pressure(self, density_step=0.0) -> None:
        density_module.compute_density_pressure(self.kernels["density"], self.particles,
                                                self.grid_buffer, self.phys_buffer,
                                                self._scalar(density_step))
        self._wall_pressure()

    def _wall_pressure(self) -> None:
        """With boundary 'adami', the walls' and bodies' pressure from the fluid's."""
        if not (self.plan.adami or self.plan.pressure_bodies):
            return
        body_acc = (self.rigid.accelerations() if self.rigid is not None
                    else self.particles.optional("body_acc", np.float64))
        density_module.wall_pressure(self.kernels["density"], self.particles,
                                     self.grid_buffer, self.phys_buffer, body_acc)

    def compute_force(self) -> None:
        force_module.compute_force(self.kernels["force"], self.particles, self.grid_buffer,
                                   self.phys_buffer)

    def compute_rates(self) -> None:
        """The density rate and the force in one neighbour pass, from the pressure of the
        density as it stands (integrator 'verlet-dualsphysics'): the Tait pressure first
        (update_density_pressure with no density step), then compute_force compiled with
        ONE_PASS, which sums the continuity rate beside the force."""
        density_module.update_pressure(self.kernels["density"], self.particles,
                                       self.grid_buffer, self.phys_buffer, self._zero)
        self._wall_pressure()
        force_module.compute_force(self.kernels["force"], self.particles, self.grid_buffer,
                                   self.phys_buffer)

    def advect(self, phase: str, dt, t=0.0) -> None:
        """One integrator phase of the fluid at simulated time t (for the settling damping)."""
        self._check_kept_table()
        advect_module.advect(self.kernels["advect"], self.particles,
                             advect_module.PHASES[phase], self._scalar(dt), self._scalar(t),
                             self.params.damping_time, self.largest_move, self.fault,
                             self.params.rho0)

    def move_body(self, phase: str, dt) -> None:
        self._check_kept_table()
        if self.rigid is None:
            return
        body_module.move_body(self.kernels["body"], self.particles, self.rigid,
                              advect_module.PHASES[phase], self._scalar(dt))

    def find_surface(self) -> np.ndarray:
        """Free-surface flags (N,) int8, scene order (gpu/surface.py)."""
        from .surface import find_surface

        return find_surface(self)

    # ------------------------------------------------------------------ the driver's view
    def step_graph(self):
        """A StepGraph for the driver to capture its steps into (gpu/graph.py), or None where
        graphs are off (the default; Simulation(cuda_graphs=True) turns them on) or would gain
        nothing (large scenes)."""
        from .graph import StepGraph, graphs_enabled

        if self.plan.one_pass:  # its Euler steps fall on every 40th: no fixed pair of steps
            return None
        if self.particles.has("x_built"):  # whether a step sorts is the host's call
            return None
        return (StepGraph(self.particles)
                if graphs_enabled(self.particles.n, self.cuda_graphs) else None)

    def clock(self, t: float):
        """The simulated-time handle the driver advances: a () float64 device array."""
        import cupy

        return cupy.full((), float(t), cupy.float64)

    def time_step(self):
        """dt [s] as a () float64 device array, computed on the device."""
        self._check_kept_table()
        return advect_module.time_step(self.kernels["advect"], self.particles, self.params,
                                       self.rigid, self.block_acc2, self.block_visc, self.fault)

    def check(self) -> tuple[int, int]:
        """(code, original particle index) of the first fault, or (NO_FAULT, -1). Sets
        `fault_time_step_calls`: how many time steps had been computed when the faulty step
        ended (the driver turns it into the step number)."""
        pending, first, calls, calls_at_fault = (int(k) for k in self.fault.get())
        if first != NO_FAULT_KEY:
            key, self.fault_time_step_calls = first, calls_at_fault
        else:
            key, self.fault_time_step_calls = pending, calls
        if key == NO_FAULT_KEY:
            self.fault_time_step_calls = None
            return NO_FAULT, -1
        return key % FAULT_CODES, key // FAULT_CODES

    @property
    def lost(self) -> int:
        """Fluid particles dropped on leaving the domain (on_leave='drop')."""
        return int(self.lost_count.get()[0])

    def state(self) -> tuple[Particles, Bodies]:
        """Host copies of the particles (scene order, float64) and bodies."""
        self._check_kept_table()
        st = self.particles
        out = self.host_particles.copy()
        # m is not among them: no kernel writes it (and it lives on the device only where
        # the masses of a kind differ, gpu/layout.py)
        for name in ("x", "v", "rho", "p", "kind", "body_id", "normal", "tangent1",
                     "tangent2", "spacing", "curved"):
            if st.has(name):
                values = st.to_scene_order(name)
                setattr(out, name, values.astype(getattr(out, name).dtype))
        return out, self.bodies_state()

    def gauge_particles(self) -> GaugeParticles:
        """The resident device arrays, sorted order, the working precision: the gauges are
        computed on the card (twinsph/gauges.py). m is the fluid's one mass where the layout
        keeps no mass array."""
        self._check_kept_table()
        st = self.particles
        mass = st.m if st.has("m") else self.kind_masses[0]  # (fluid, wall, body)
        return GaugeParticles(st.x, st.v, st.p, st.rho, mass, st.kind)

    def bodies_state(self) -> Bodies:
        if self.rigid is None:
            return self.host_bodies.copy()
        return self.rigid.state()

    def front_position(self) -> float:
        """Surge front: the largest x among fluid particles with at least 3 fluid neighbours
        inside the support (reduced on the device); NaN if there is none."""
        import cupy

        st = self.particles
        self._check_kept_table()
        held = (st.kind == FLUID) & (st.n_fluid_neighbours >= 3)
        front = cupy.where(held, st.x[:, 0], -cupy.inf).max()
        value = float(front)
        return value if value > -np.inf else float("nan")

    def fluid_neighbour_counts(self) -> np.ndarray:
        self._check_kept_table()
        return self.particles.to_scene_order("n_fluid_neighbours").astype(np.int64)

    def derivatives(self) -> dict[str, np.ndarray]:
        """The last evaluation's rates in scene order, float64 (tests, comparisons)."""
        self._check_kept_table()
        st = self.particles
        n, dim = st.n, st.dim
        contact = (st.to_scene_order("contact_acc") if st.has("contact_acc")
                   else np.zeros((n, dim)))
        return {"drho": st.to_scene_order("drho"), "acc": st.to_scene_order("acc"),
                "contact_acc": contact, "visc_max": st.to_scene_order("visc_max")}

    RESTART_FIELDS = ("drho", "acc", "contact_acc", "visc_max", "shift", "n_fluid_neighbours")

    def _restart_fields(self) -> tuple[str, ...]:
        """RESTART_FIELDS, and v^{n-1}, rho^{n-1} for 'verlet-dualsphysics' (as the reference)."""
        return self.RESTART_FIELDS + (("v_start", "rho_start") if self.plan.one_pass else ())

    def restart_state(self) -> dict[str, np.ndarray]:
        """What a checkpoint needs beyond the particles and bodies (scene order): the last
        evaluation's rates and neighbour counts, the shift, the lost count; with a table
        skin, x_built and table_moved (reference/backend.py restart_state)."""
        self._check_kept_table()
        st = self.particles
        out = {}
        for name in self._restart_fields():
            if st.has(name):
                out[name] = st.to_scene_order(name)
            else:  # a term this scene does not run: the reference's placeholder shape
                out[name] = np.zeros((st.n, st.dim) if name == "contact_acc" else (1, st.dim))
        out["lost"] = np.array(self.lost)
        if st.has("x_built"):
            out["x_built"] = st.to_scene_order("x_built")
            out["table_moved"] = np.array(self.moved)
        return out

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        """Load `restart_state()` arrays back, right after construction from the saved
        particles: sort as the saved run had (the table of the saved positions gives the
        same order), then write the saved rates in that sorted order, so the run goes on
        bit-identically. After the sort, not before: the recomputed arrays (acc, drho, ...)
        are not gathered by build_table, and the next step's first kick reads them."""
        import cupy

        st = self.particles
        loaded = {}
        for name in self._restart_fields():
            if not st.has(name):
                continue
            if name not in saved:
                raise ValueError(f"checkpoint has no field {name!r}: it was not written by "
                                 f"a {self.params.integrator!r} run")
            target = st.array(name)
            values = np.asarray(saved[name])
            if values.size != target.size:
                raise ValueError(f"checkpoint field {name!r} has shape {values.shape}, "
                                 f"expected {tuple(target.shape)}")
            loaded[name] = cupy.asarray(values.reshape(target.shape).astype(target.dtype))
        self.lost_count[...] = int(saved["lost"])
        if st.has("x_built") and "x_built" in saved:
            # the table of the positions it was built from (still in scene order here),
            # then the positions of now (reference/backend.py restore)
            loaded["x"] = st.x.copy()
            st.x[...] = cupy.asarray(np.asarray(saved["x_built"]).astype(st.x.dtype))
        self.build_table()
        if st.has("x_built") and "table_moved" in saved:
            self.moved = tuple(float(m) for m in saved["table_moved"])
        scene_index = st.original_id  # of each sorted row
        for name, values in loaded.items():
            st.array(name)[...] = values[scene_index]

    def neighbour_pairs(self) -> np.ndarray:
        """(P, 2) ordered pairs within the support, found through the table (scene indices)."""
        self._check_kept_table()
        return table_module.neighbour_pairs(self.kernels["table"], self.particles,
                                            self.grid_buffer, self.phys_buffer)
