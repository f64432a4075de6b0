"""The driver: set a scene up, run the time loop through the stage interface, record.

The driver knows a backend only through its stages (`build_table`,
`compute_density_pressure`, `compute_force`, `advect`, `move_body`; `compute_rates`, both
pair sums in one neighbour pass, for the 'verlet-dualsphysics' integrator) and a few read-outs
(`time_step`, `check`, `state`). The integrator's phases are spelled out once, here, for
both backends.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .backends import make_backend, resolve_backend
from .estimate import MAX_STEPS, check_estimate, check_memory, estimate_run
from .faults import NO_FAULT, SimulationFault
from .geometry import build_particles, default_domain
from .particles import BODY, FLUID, WALL, Particles
from .plan import STAGES, StagePlan, make_plan
from .ranks.world import world_rank, world_size
from .recorder import MAX_CHECKPOINTS, MAX_SAMPLES, MAX_SNAPSHOTS, Recorder, check_interval
from .scene import VERLET_EULER_EVERY, Parameters, Scene, check_run_settings, require_scene


@dataclass
class SimulationResult:
    """What a run returns. Arrays are NumPy, SI units."""

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    kind: np.ndarray
    body_id: np.ndarray
    bodies: dict[str, np.ndarray]  # per-body time series, see `Recorder`
    front: dict[str, np.ndarray]  # {"t": (S,), "x": (S,)} surge front, if the scene has one
    gauges: dict[str, np.ndarray]  # {column: (S,)} from `simulate(gauges=...)`
    steps: int
    t: float
    wall_time: float
    stage_times: dict[str, float]
    plan: StagePlan
    params: Parameters
    backend: str
    precision: str
    device: str
    lost: int
    particle_counts: dict[str, int] = field(default_factory=dict)
    out: Path | None = None
    steps_run: int | None = None  # this run's own steps (a restart's since its checkpoint)
    compile_time: float = 0.0  # [s] the first call of each stage less a typical call
    #: this run's wall time less the compilation in it, over its own steps and particles
    ns_per_particle_step: float | None = None


def _validate_layout(particles: Particles, params: Parameters, domain) -> None:
    if particles.n == 0:
        raise ValueError("scene has no particles: add a fluid box, fluid particles or a body")
    lo, hi = (np.asarray(b) for b in domain)
    inside = np.all((particles.x >= lo) & (particles.x < hi), axis=1)
    if not inside.all():
        first = int(np.flatnonzero(~inside)[0])
        raise ValueError(
            f"particle {first} at {particles.x[first].tolist()} is outside the domain "
            f"{lo.tolist()} .. {hi.tolist()}: widen 'domain' or move the shapes"
        )
    if params.periodic and (particles.kind != FLUID).any():
        raise ValueError(
            f"periodic={params.periodic!r} with walls or bodies is not supported: "
            "periodic scenes hold fluid only"
        )


class Simulation:
    """A scene made ready to run on one backend; `run` advances it to t_end."""

    stopped_between_steps = False  # set when Ctrl-C stopped `run` at a step's end

    def __init__(self, scene: Scene, backend: str = "auto", precision: str | None = None,
                 cuda_graphs: bool = False):
        """`cuda_graphs`: on the GPU, replay the steps of scenes under 5e5 particles from
        captured CUDA graphs (gpu/graph.py; 8-11% faster on small scenes, the same bits)."""
        self.scene = require_scene(scene)
        params = scene.resolve()
        # before any work: a backend that cannot run the scene, or a scene that cannot fit
        # the host's memory, is refused here
        resolved = resolve_backend(backend)
        estimate = estimate_run(scene, 0.0, resolved[0], precision, params)
        if estimate.particles == 0:
            raise ValueError("scene has no particles: add a fluid box, fluid particles or a "
                             "body")
        check_memory(estimate)
        particles, bodies = build_particles(scene, params)
        domain = default_domain(particles, params)
        _validate_layout(particles, params, domain)
        self._setup(params, particles, bodies, domain, backend, precision, resolved,
                    cuda_graphs)
        self.steps = 0
        self._step_graph = None  # set on the first _advance (False: the backend has none)
        self._first_backend_step, self._setup_time_steps = 0, 1  # for fault step numbers
        self._clock = self.backend.clock(0.0)
        self._evaluate()
        if self.plan.has_bodies:
            self._stage("move_body", "forces_only", 0.0)
        self._dt = self.backend.time_step()
        self._read_clock()
        self._check()

    def _setup(self, params, particles, bodies, domain, backend, precision,
               resolved=None, cuda_graphs: bool = False) -> None:
        self.params = params
        self.domain = domain
        self.plan = make_plan(params, particles)
        self.backend_name, self.backend_reason = resolved or resolve_backend(backend)
        self.backend = make_backend(self.backend_name, particles, bodies, params, self.plan,
                                    domain, precision, cuda_graphs=cuda_graphs)
        self.particle_counts = {
            "total": particles.n,
            "fluid": particles.count(FLUID),
            "wall": particles.count(WALL),
            "body": particles.count(BODY),
        }
        self.stage_times = {s: 0.0 for s in (*STAGES, *self.plan.stages)}
        self._first_calls: dict[str, tuple[float, float]] = {}  # stage: (seconds, start)
        self._stage_calls: dict[str, int] = {}
        self.restarted_from: dict | None = None

    @classmethod
    def estimate(cls, scene: Scene, t_end: float, backend: str = "auto",
                 precision: str | None = None):
        """A `twinsph.estimate.RunEstimate` of running `scene` to `t_end` [s] on `backend`:
        particles, memory, steps and a wall-time range, from the shapes alone (nothing is
        allocated)."""
        t_end, _ = check_run_settings(t_end)
        return estimate_run(require_scene(scene), t_end, resolve_backend(backend)[0],
                            precision)

    def timings(self, since: float | None = None) -> tuple[dict[str, float], float, float]:
        """(stage times [s], compile time [s], compile time in stage calls that began at or
        after the perf_counter time `since`). A stage's first call compiles it (Numba, CuPy)
        or loads it from the cache: its compile time is that call less a typical later call
        (their mean), and the stage time keeps the typical call."""
        stage_times, compile_total, compile_since = {}, 0.0, 0.0
        for name, total in self.stage_times.items():
            first = self._first_calls.get(name)
            if first is None:
                stage_times[name] = total
                continue
            seconds, started = first
            later = self._stage_calls[name] - 1
            typical = min(seconds, total / later) if later else 0.0
            compile_time = seconds - typical
            stage_times[name] = total + typical
            compile_total += compile_time
            if since is not None and started >= since:
                compile_since += compile_time
        return stage_times, compile_total, compile_since

    @classmethod
    def from_checkpoint(cls, path, backend: str | None = None,
                        precision: str | None = None, cuda_graphs: bool = False) -> Simulation:
        """The run saved at `path` (twinsph.checkpoint), ready to go on; by default on the
        backend and in the precision it was saved from (bit-identical continuation there)."""
        from .checkpoint import read_checkpoint

        saved = read_checkpoint(path)
        meta = saved["meta"]
        sim = cls.__new__(cls)
        sim.scene = saved["scene"]  # None for a checkpoint written without its scene
        sim._setup(saved["params"], saved["particles"], saved["bodies"],
                   tuple(np.asarray(b) for b in meta["domain"]), backend or meta["backend"],
                   precision or meta["precision"], cuda_graphs=cuda_graphs)
        sim.backend.restore(saved["backend"])
        sim.steps = int(meta["steps"])
        sim._step_graph = None
        sim._first_backend_step, sim._setup_time_steps = sim.steps, 0
        sim.restarted_from = {"path": str(path), "t": float(meta["t"]), "step": sim.steps,
                              "case": meta.get("case"),
                              "git_commit": meta.get("git_commit"),
                              "versions": meta.get("versions")}
        sim.saved_case = meta.get("case"), meta.get("case_parameters") or {}
        sim._clock = sim.backend.clock(meta["t"])
        sim._dt = sim.backend.clock(meta["dt"])
        sim._read_clock()
        sim._check()
        return sim

    # ----------------------------------------------------------------- one step
    def _stage(self, name: str, *args) -> None:
        start = time.perf_counter()
        getattr(self.backend, name)(*args)
        seconds = time.perf_counter() - start
        calls = self._stage_calls.get(name, 0)
        self._stage_calls[name] = calls + 1
        if calls == 0:  # the compiling call: kept apart (`timings`)
            self._first_calls[name] = (seconds, start)
        else:
            self.stage_times[name] += seconds

    def _evaluate(self, density_step=0.0) -> None:
        self._stage("build_table")
        if self.plan.one_pass:
            self._stage("compute_rates")
            return
        self._stage("compute_density_pressure", density_step)
        self._stage("compute_force")

    def _update(self, phase: str, dt) -> None:
        self._stage("advect", phase, dt, self._clock)
        if self.plan.has_bodies:
            self._stage("move_body", phase, dt)

    def step(self) -> None:
        """One full time step (one or two force evaluations, by the integrator).

        `dt` and the clock are the backend's handles (a float on the reference, a device
        scalar on the GPU), so a step never waits for the device.
        """
        dt = self._dt
        if self.plan.integrator == "verlet":
            half_dt = 0.5 * dt  # one device op on the GPU, so computed once
            self._update("kick", dt)
            if self.plan.density_method == "continuity":
                self._stage("compute_density_pressure", half_dt)
            self._update("drift", dt)
            self._evaluate(density_step=half_dt)
            self._update("kick", dt)
        elif self.plan.one_pass:
            # DualSPHysics's Verlet: phi^{n+1} = phi^{n-1} + 2 dt F^n, and an Euler step
            # phi^{n+1} = phi^n + dt F^n at the first step and every VERLET_EULER_EVERY-th,
            # which ties the odd and even sequences together (reference/advect.py)
            euler = self.steps % VERLET_EULER_EVERY == 0
            self._update("verlet-euler" if euler else "verlet-step", dt)
            self._evaluate()
        else:
            self._update("predict", dt)
            self._evaluate()
            self._update("correct", dt)
            self._evaluate()
            if self.plan.has_bodies:
                self._stage("move_body", "forces_only", 0.0)
        self._clock = self._clock + dt
        self.steps += 1
        self._dt = self.backend.time_step()

    def _advance(self, count: int) -> None:
        """`count` steps: replays of the backend's step graph where it has one (the GPU,
        small scenes: gpu/graph.py), eager steps for the rest. The first call is always
        eager, so that every kernel is compiled before a graph is captured."""
        graph = self._step_graph
        if graph is None:
            self._step_graph = graph = self.backend.step_graph() or False
            for _ in range(count):
                self.step()
            return
        if graph is not False and graph.graph is None and graph.failure is None:
            graph.capture(self)
        if graph is not False and graph.graph is not None:
            start = time.perf_counter()
            while count >= graph.steps:
                if not graph.matches():  # buffer roles swapped by an odd eager step
                    self.step()
                    count -= 1
                    continue
                graph.launch(self)
                self.steps += graph.steps
                count -= graph.steps
            self.stage_times["graph_replays"] = (self.stage_times.get("graph_replays", 0.0)
                                                 + time.perf_counter() - start)
        for _ in range(count):
            self.step()

    def _read_clock(self) -> None:
        """Bring the clock and the step size to the host (on the GPU: one small copy)."""
        self.t = float(self._clock)
        self.dt = float(self._dt)

    def _check(self) -> None:
        code, particle = self.backend.check()
        if code == NO_FAULT:
            return
        step, seen, t = self.steps, "", self.t
        calls = self.backend.fault_time_step_calls
        if calls is not None:  # the GPU's record says which step; the host read it later
            # the step that ended with time_step call number calls + 1 (set-up makes one)
            step = self._first_backend_step + calls - self._setup_time_steps + 1
            if step != self.steps:
                seen = f"seen when the record was read at step {self.steps}, t = {self.t:.6g} s"
                t = math.nan
        detail = "; ".join(d for d in (seen, self.backend.fault_place) if d)
        raise SimulationFault(code, step, t, particle, detail)

    # ----------------------------------------------------------------- the loop
    def _steps_to_next_read(self, next_event: float, steps_left: int | None) -> int:
        """Steps before the next look at the clock: the backend's read interval, fewer when
        a sample, output or the end is predicted sooner (from the last dt)."""
        count = self.backend.read_interval
        if self.dt > 0 and math.isfinite(next_event):
            count = min(count, max(1, math.ceil((next_event - self.t) / self.dt)))
        if steps_left is not None:
            count = min(count, steps_left)
        return max(1, count)

    def run(self, t_end: float, recorder: Recorder | None = None, progress: bool = True,
            max_steps: int | None = None) -> None:
        """Advance to t >= t_end (or max_steps more steps), sampling into `recorder`."""
        t_end, max_steps = check_run_settings(t_end, max_steps)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=t_end, unit="s", desc="simulated time",
                       bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]"
                       "{postfix}")
        start_steps = self.steps
        wall_start = time.perf_counter()
        if recorder is not None:
            recorder.sample(self, force=True)
        with _ctrl_c_between_steps() as interrupted:
            self._loop(t_end, recorder, bar, max_steps, start_steps, wall_start, interrupted)

    def _loop(self, t_end, recorder, bar, max_steps, start_steps, wall_start,
              interrupted) -> None:
        """The time loop of `run`: steps between host reads, then check, sample, report."""
        last_refresh = 0.0
        try:
            while self.t < t_end:
                steps_left = None if max_steps is None else max_steps - (self.steps - start_steps)
                if steps_left is not None and steps_left <= 0:
                    break
                next_event = t_end
                if recorder is not None:
                    next_event = min(next_event, recorder.next_event_time())
                self._advance(self._steps_to_next_read(next_event, steps_left))
                self._read_clock()
                self._check()
                if interrupted():  # Ctrl-C, taken here: the state is that of a whole step
                    self.stopped_between_steps = True
                    raise KeyboardInterrupt
                if recorder is not None:
                    recorder.sample(self)
                if bar is not None and time.perf_counter() - last_refresh > 0.2:
                    last_refresh = time.perf_counter()
                    bar.n = min(self.t, t_end)
                    elapsed = time.perf_counter() - wall_start
                    bar.set_postfix_str(
                        f"N={self.particle_counts['total']} step={self.steps} "
                        f"{(self.steps - start_steps) / max(elapsed, 1e-9):.0f} steps/s",
                        refresh=False,
                    )
                    bar.refresh()
        finally:
            if bar is not None:
                bar.n = min(self.t, t_end)
                bar.close()
        if recorder is not None:
            recorder.sample(self, force=True)

    def result(self, recorder: Recorder | None, wall_time: float, out: Path | None,
               steps_run: int | None = None, compile_time: float = 0.0):
        particles, _ = self.backend.state()
        rec = recorder or Recorder(self)
        stage_times, _, _ = self.timings()
        return SimulationResult(
            x=particles.x, v=particles.v, rho=particles.rho, p=particles.p,
            kind=particles.kind, body_id=particles.body_id,
            bodies=rec.body_series(), front=rec.front_series(), gauges=rec.gauge_series(),
            steps=self.steps, t=self.t, wall_time=wall_time,
            stage_times=stage_times, plan=self.plan, params=self.params,
            backend=self.backend_name, precision=self.backend.precision,
            device=self.backend.device, lost=self.backend.lost,
            particle_counts=dict(self.particle_counts), out=out,
            steps_run=self.steps if steps_run is None else steps_run,
            compile_time=compile_time,
        )


@contextlib.contextmanager
def _ctrl_c_between_steps():
    """Ctrl-C during a run is held until the step in progress (and the rest of the read
    interval) is done, so that what the run keeps (the last checkpoint) is a whole step;
    a second Ctrl-C interrupts at once. Yields a callable: was Ctrl-C pressed?"""
    pressed = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False  # signal handlers belong to the main thread
        return

    def hold(signum, frame):
        pressed.append(signum)
        signal.signal(signal.SIGINT, previous)  # the next Ctrl-C goes through

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield lambda: bool(pressed)
    finally:
        signal.signal(signal.SIGINT, previous)


def simulate(
    scene: Scene | None,
    backend: str = "auto",
    t_end: float = 1.0,
    precision: str | None = None,
    out: str | Path | None = None,
    progress: bool = True,
    output_interval: float | None = None,
    sample_interval: float | None = None,
    max_steps: int | None = None,
    case: str | None = None,
    case_params: dict | None = None,
    gauges=None,
    checkpoint_interval: float | None = None,
    restart: str | Path | None = None,
    vtk: bool = False,
    surface: bool = False,
    allow_long: bool = False,
    cuda_graphs: bool = False,
) -> SimulationResult:
    """Run `scene` to `t_end` seconds on `backend` ('auto', 'reference', 'gpu').

    With `out`, writes snapshots (`.npz`, every `output_interval` s of simulated time,
    default t_end/20) and `run.json` there (at the start, at each snapshot, at the end).
    Time series (bodies, surge front, and the `gauges`, a `twinsph.gauges.Gauges`, written
    to gauges.csv) are sampled every `sample_interval` s (default t_end/200). With `out`
    and `checkpoint_interval`, writes `checkpoint.npz` there every that many seconds of
    simulated time, atomically, and once more if the run is interrupted (Ctrl-C).
    `restart` (a checkpoint path) goes on from a checkpoint instead of starting the scene:
    `scene` may then be None, and a `scene` or `case` given must be the checkpoint's
    (twinsph.checkpoint.check_restart; only t_end, the outputs, the backend and the
    precision may change). With `out`, `vtk` writes a ParaView .vtu beside each snapshot
    and `snapshots.pvd` (twinsph.paraview), and `surface` runs the backend's find_surface
    stage at each snapshot and stores its flags (for pictures; twinsph.render).

    Before any work (twinsph.estimate): a scene that cannot fit the host's (or the
    device's) memory is refused, and so is a run of more than 1e8 steps unless
    `allow_long`; an output folder that cannot be written raises OSError naming it.
    `cuda_graphs`: see `Simulation`. Returns a `SimulationResult`.
    """
    from .checkpoint import check_restart, read_checkpoint
    from .output import RunWriter, check_output_folder

    t_end, max_steps = check_run_settings(t_end, max_steps)
    if restart is None and scene is not None:
        require_scene(scene)
    sample_interval = check_interval("sample_interval", sample_interval, t_end, MAX_SAMPLES)
    output_interval = check_interval("output_interval", output_interval, t_end, MAX_SNAPSHOTS)
    checkpoint_interval = check_interval("checkpoint_interval", checkpoint_interval, t_end,
                                         MAX_CHECKPOINTS)
    if checkpoint_interval is not None and out is None:
        raise ValueError(f"checkpoint_interval={checkpoint_interval!r} is not valid without "
                         "out=: checkpoints are written in the output folder")
    if out is not None and world_rank() == 0:  # under mpiexec, rank 0 writes the folder
        check_output_folder(Path(out))
    estimate = None
    if restart is not None:
        check_restart(read_checkpoint(restart), restart, scene=scene, case=case)
        sim = Simulation.from_checkpoint(restart, backend=None if backend == "auto" else backend,
                                         precision=precision, cuda_graphs=cuda_graphs)
        if case is None and sim.restarted_from["case"] is not None:
            case, case_params = sim.saved_case
    elif scene is None:
        raise ValueError("scene=None is not valid: give a scene, or restart= a checkpoint")
    else:
        estimate = estimate_run(scene, t_end, resolve_backend(backend)[0], precision)
        check_estimate(estimate, allow_long=allow_long, max_steps=max_steps)
        sim = Simulation(scene, backend=backend, precision=precision, cuda_graphs=cuda_graphs)
    if restart is not None and not allow_long:
        steps_left = math.ceil(max(0.0, t_end - sim.t) / sim.dt) if sim.dt > 0 else 0
        if max_steps is not None:
            steps_left = min(steps_left, max_steps)
        if steps_left > MAX_STEPS:
            raise ValueError(f"t_end={t_end!r} needs about {steps_left:.3g} more steps from "
                             f"the checkpoint (dt = {sim.dt:.3g} s), more than the "
                             f"{MAX_STEPS:.0e} a run takes unless asked for: pass "
                             "allow_long=True (--allow-long)")
    if gauges is not None:
        gauges.check(sim.params.dim)
    recorder = Recorder(sim, sample_interval=sample_interval or max(t_end, 1e-12) / 200)
    recorder.gauges = gauges
    writer = None
    if out is not None:
        writer_class = RunWriter
        if world_size() > 1:  # rank 0 writes, every rank gathers (twinsph/ranks/output.py)
            from .ranks.output import RankWriter as writer_class
        writer = writer_class(Path(out), sim, case=case, case_params=case_params,
                              output_interval=output_interval or max(t_end, 1e-12) / 20,
                              checkpoint_interval=checkpoint_interval, vtk=vtk,
                              surface=surface, gauges=gauges,
                              estimate=estimate.as_dict() if estimate is not None else None)
        recorder.writer = writer
    start_steps = sim.steps
    wall_start = time.perf_counter()
    if writer is not None:
        writer.started(sim, wall_start)
    try:
        sim.run(t_end, recorder=recorder, progress=progress and world_rank() == 0,
                max_steps=max_steps)
    except (SimulationFault, KeyboardInterrupt) as stop:
        # a second Ctrl-C stops mid-step: the last checkpoint written stays the last one
        if (writer is not None and isinstance(stop, KeyboardInterrupt)
                and sim.stopped_between_steps):
            writer.write_checkpoint(sim)
        if writer is not None:
            writer.finish(sim, recorder, time.perf_counter() - wall_start, stopped=str(stop)
                          or type(stop).__name__)
        raise
    wall = time.perf_counter() - wall_start
    if writer is not None:
        writer.finish(sim, recorder, wall)
    _, compile_time, compile_in_run = sim.timings(since=wall_start)
    result = sim.result(recorder, wall, Path(out) if out is not None else None,
                        steps_run=sim.steps - start_steps, compile_time=compile_time)
    result.ns_per_particle_step = (1e9 * max(0.0, wall - compile_in_run)
                                   / max(1, result.steps_run)
                                   / max(1, sim.particle_counts["total"]))
    return result
