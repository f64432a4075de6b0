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
from .faults import NO_FAULT, SimulationFault
from .geometry import build_particles, default_domain
from .particles import BODY, FLUID, WALL, Particles
from .plan import STAGES, StagePlan, make_plan
from .recorder import Recorder
from .scene import VERLET_EULER_EVERY, Parameters, Scene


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

    def __init__(self, scene: Scene, backend: str = "auto", precision: str | None = None):
        self.scene = scene
        params = scene.resolve()
        # before any work: a backend that cannot run the scene is refused here
        resolved = resolve_backend(backend)
        particles, bodies = build_particles(scene, params)
        domain = default_domain(particles, params)
        _validate_layout(particles, params, domain)
        self._setup(params, particles, bodies, domain, backend, precision, resolved)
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
               resolved=None) -> None:
        self.params = params
        self.domain = domain
        self.plan = make_plan(params, particles)
        self.backend_name, self.backend_reason = resolved or resolve_backend(backend)
        self.backend = make_backend(self.backend_name, particles, bodies, params, self.plan,
                                    domain, precision)
        self.particle_counts = {
            "total": particles.n,
            "fluid": particles.count(FLUID),
            "wall": particles.count(WALL),
            "body": particles.count(BODY),
        }
        self.stage_times = {s: 0.0 for s in (*STAGES, *self.plan.stages)}

    @classmethod
    def from_checkpoint(cls, path, backend: str | None = None,
                        precision: str | None = None) -> Simulation:
        """The run saved at `path` (twinsph.checkpoint), ready to go on; by default on the
        backend and in the precision it was saved from (bit-identical continuation there)."""
        from .checkpoint import read_checkpoint

        saved = read_checkpoint(path)
        meta = saved["meta"]
        sim = cls.__new__(cls)
        sim.scene = None
        sim._setup(saved["params"], saved["particles"], saved["bodies"],
                   tuple(np.asarray(b) for b in meta["domain"]), backend or meta["backend"],
                   precision or meta["precision"])
        if not hasattr(sim.backend, "restore"):
            raise ValueError(f"backend={sim.backend_name!r} cannot restart from a checkpoint "
                             "yet: use backend='reference'")
        sim.backend.restore(saved["backend"])
        sim.steps = int(meta["steps"])
        sim._step_graph = None
        sim._first_backend_step, sim._setup_time_steps = sim.steps, 0
        sim.stage_times.update(meta["stage_times"])
        sim._clock = sim.backend.clock(meta["t"])
        sim._dt = sim.backend.clock(meta["dt"])
        sim._read_clock()
        sim._check()
        return sim

    # ----------------------------------------------------------------- one step
    def _stage(self, name: str, *args) -> None:
        start = time.perf_counter()
        getattr(self.backend, name)(*args)
        self.stage_times[name] += time.perf_counter() - start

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
            make = getattr(self.backend, "step_graph", None)
            self._step_graph = graph = (make() if make is not None else None) or False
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
        step, detail = self.steps, ""
        calls = getattr(self.backend, "fault_time_step_calls", None)
        if calls is not None:  # the GPU's record says which step; the host read it later
            # the step that ended with time_step call number calls + 1 (set-up makes one)
            step = self._first_backend_step + calls - self._setup_time_steps + 1
            if step != self.steps:
                detail = f"seen when the record was read at step {self.steps}, t = {self.t:.6g} s"
        raise SimulationFault(code, step, self.t if not detail else math.nan, particle, detail)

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
        if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end >= 0):
            raise ValueError(f"t_end={t_end!r} is not valid: expected a finite time >= 0 [s]")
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

    def result(self, recorder: Recorder | None, wall_time: float, out: Path | None):
        particles, _ = self.backend.state()
        rec = recorder or Recorder(self)
        return SimulationResult(
            x=particles.x, v=particles.v, rho=particles.rho, p=particles.p,
            kind=particles.kind, body_id=particles.body_id,
            bodies=rec.body_series(), front=rec.front_series(), gauges=rec.gauge_series(),
            steps=self.steps, t=self.t, wall_time=wall_time,
            stage_times=dict(self.stage_times), plan=self.plan, params=self.params,
            backend=self.backend_name, precision=self.backend.precision,
            device=self.backend.device, lost=getattr(self.backend, "lost", 0),
            particle_counts=dict(self.particle_counts), out=out,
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
) -> SimulationResult:
    """Run `scene` to `t_end` seconds on `backend` ('auto', 'reference', 'gpu').

    With `out`, writes snapshots (`.npz`, every `output_interval` s of simulated time,
    default t_end/20) and `run.json` there. Time series (bodies, surge front, and the
    `gauges`, a `twinsph.gauges.Gauges`, written to gauges.csv) are sampled every
    `sample_interval` s (default t_end/200). With `out` and `checkpoint_interval`, writes
    `checkpoint.npz` there every that many seconds of simulated time, atomically, and once
    more if the run is interrupted (Ctrl-C). `restart` (a checkpoint path; `scene` may then
    be None) goes on from a checkpoint instead of starting the scene. With `out`, `vtk`
    writes a ParaView .vtu beside each snapshot and `snapshots.pvd` (twinsph.paraview), and
    `surface` runs the backend's find_surface stage at each snapshot and stores its flags
    (for pictures; twinsph.render). Returns a `SimulationResult`.
    """
    from .output import RunWriter

    if restart is not None:
        sim = Simulation.from_checkpoint(restart, backend=None if backend == "auto" else backend,
                                         precision=precision)
    elif scene is None:
        raise ValueError("scene=None is not valid: give a scene, or restart= a checkpoint")
    else:
        sim = Simulation(scene, backend=backend, precision=precision)
    recorder = Recorder(sim, sample_interval=sample_interval or max(t_end, 1e-12) / 200)
    recorder.gauges = gauges
    writer = None
    if out is not None:
        writer = RunWriter(Path(out), sim, case=case, case_params=case_params,
                           output_interval=output_interval or max(t_end, 1e-12) / 20,
                           checkpoint_interval=checkpoint_interval, vtk=vtk,
                           surface=surface)
        recorder.writer = writer
    wall_start = time.perf_counter()
    try:
        sim.run(t_end, recorder=recorder, progress=progress, max_steps=max_steps)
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
    return sim.result(recorder, wall, Path(out) if out is not None else None)

