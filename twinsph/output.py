"""Run outputs: snapshots (`snapshots/snap_NNNNN.npz`, optionally `.vtu` beside them and
`snapshots.pvd`), time series and `run.json`.

run.json is written when the run starts (`status` 'running'), rewritten at each snapshot
and finished at the end ('finished', or 'stopped' with why), so a run killed on the way
leaves a record that lists the snapshots it wrote. Every file is written atomically
(twinsph.atomic) with the mode 0666 less the umask. A folder that cannot be written, or a
full disk, raises `OSError` naming the path.
"""

from __future__ import annotations

import errno
import io
import json
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

from . import __version__
from .atomic import atomic_write_bytes, atomic_write_text

SNAPSHOT_FIELDS = ("x", "v", "rho", "p", "kind", "body_id")


def git_commit() -> str:
    """The commit of the checkout twinsph runs from, or 'unknown' (installed from a wheel).
    TWINSPH_GIT_COMMIT, where set, wins: a copy of the tree on another machine (the device)
    may carry no git, or one that is not the copy's."""
    given = os.environ.get("TWINSPH_GIT_COMMIT")
    if given:
        return given
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=True)
        return out.stdout.strip()
    except Exception:
        return "unknown"


def versions() -> dict[str, str]:
    import numba

    return {"twinsph": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "python": platform.python_version()}


def check_output_folder(out: Path) -> Path:
    """Make `out` (and its parents) and check that a file can be written there, before any
    work; raises OSError naming the path: NotADirectoryError where `out` or a parent is a
    file, PermissionError, or OSError (a read-only filesystem, a full disk)."""
    out = Path(out)
    for folder in (out, *out.parents):
        if folder.exists() and not folder.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "it is a file, not a folder", str(folder))
    out.mkdir(parents=True, exist_ok=True)
    probe = out / ".twinsph-write-check"
    atomic_write_bytes(probe, b"")
    probe.unlink()
    return out


def csv_text(columns: list[str], table: np.ndarray) -> str:
    """A CSV file's text: one header line with one field per column (names hold no comma
    or quote), then one line per row, floats written with 17 significant digits."""
    for name in columns:
        if "," in name or '"' in name:
            raise ValueError(f"column name {name!r} is not valid in a CSV header: no , or \"")
    buffer = io.StringIO()
    np.savetxt(buffer, np.asarray(table, dtype=np.float64).reshape(len(table), len(columns)),
               delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    return buffer.getvalue()


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def surface_flags(backend) -> np.ndarray:
    """Free-surface flags (N,) int8, scene order, of a backend's current state (its
    `find_surface` stage, run only when pictures are asked for)."""
    return backend.find_surface()


class RunWriter:
    """Writes a run's run.json (at once, at each snapshot and at the end), its snapshots at a
    fixed simulated-time interval, its checkpoints and its time series."""

    def __init__(self, out: Path, sim, case: str | None, case_params: dict | None,
                 output_interval: float, checkpoint_interval: float | None = None,
                 vtk: bool = False, surface: bool = False, gauges=None,
                 estimate: dict | None = None) -> None:
        if not (output_interval > 0):
            raise ValueError(f"output_interval={output_interval!r} is not valid: expected > 0 s")
        self.out = Path(out)
        self.case = case
        self.case_params = case_params or {}
        self.output_interval = output_interval
        self.next_output = sim.t
        self.snapshots: list[dict] = []
        if checkpoint_interval is not None and not checkpoint_interval > 0:
            raise ValueError(f"checkpoint_interval={checkpoint_interval!r} is not valid: "
                             "expected > 0 s")
        self.checkpoint_interval = checkpoint_interval
        self.next_checkpoint = sim.t + (checkpoint_interval or np.inf)
        self.vtk = vtk  # a .vtu beside each snapshot, and snapshots.pvd (twinsph.paraview)
        self.surface = surface  # free-surface flags in each snapshot (for pictures)
        self.gauges = gauges  # a twinsph.gauges.Gauges: where its columns sample, in run.json
        self.estimate = estimate
        self.start_steps = sim.steps  # this run's own steps: its speed counts only those
        self.wall_start = None  # set by `started`
        self.series: dict[str, str] = {}
        self._prepare_folder()

    def _prepare_folder(self) -> None:
        """The run folder and its snapshots/ folder, checked writable."""
        check_output_folder(self.out)
        (self.out / "snapshots").mkdir(parents=True, exist_ok=True)

    def started(self, sim, wall_start: float) -> None:
        """Write run.json with `status` 'running' (before the first step)."""
        self.wall_start = wall_start
        self.write_record(sim, status="running")

    def write_checkpoint(self, sim) -> Path | None:
        """checkpoint.npz in the run folder (atomic), if checkpoints were asked for."""
        if self.checkpoint_interval is None:
            return None
        from .checkpoint import write_checkpoint

        return write_checkpoint(self.out / "checkpoint.npz", sim, case=self.case,
                                case_params=self.case_params)

    def maybe_snapshot(self, sim) -> None:
        if sim.t >= self.next_checkpoint:
            self.write_checkpoint(sim)
            while self.next_checkpoint <= sim.t:
                self.next_checkpoint += self.checkpoint_interval
        if sim.t + 1e-12 * max(1.0, sim.t) < self.next_output:
            return
        self.write_snapshot(sim)
        self.write_record(sim, status="running")
        while self.next_output <= sim.t:
            self.next_output += self.output_interval

    def write_snapshot(self, sim, stopped: str | None = None) -> Path:
        """snapshots/snap_NNNNN.npz of the state now; `stopped` marks the last one of a run
        that stopped on a fault or an interrupt (its state may hold the fault's NaN)."""
        particles, _ = sim.backend.state()
        index = len(self.snapshots)
        path = self.out / "snapshots" / f"snap_{index:05d}.npz"
        fields = {f: getattr(particles, f) for f in SNAPSHOT_FIELDS}
        # the surface stage needs finite positions (a fault's state may not have them)
        if self.surface and np.isfinite(particles.x).all():
            fields["surface"] = surface_flags(sim.backend)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, t=sim.t, step=sim.steps, **fields)
        atomic_write_bytes(path, buffer.getvalue())
        entry = {"index": index, "t": sim.t, "step": sim.steps,
                 "file": str(path.relative_to(self.out))}
        if stopped is not None:
            entry["stopped"] = stopped
        if self.vtk:
            from .paraview import vtu_path_of, write_pvd, write_vtu

            vtu = write_vtu(vtu_path_of(path), {"t": sim.t, **fields})
            entry["vtk"] = str(vtu.relative_to(self.out))
        self.snapshots.append(entry)
        if self.vtk:  # rewritten each time, so that a stopped run opens in ParaView too
            write_pvd(self.out / "snapshots.pvd",
                      [(s["t"], self.out / s["vtk"]) for s in self.snapshots])
        return path

    def write_series(self, recorder) -> None:
        """front.csv, gauges.csv and bodies.npz, from what `recorder` sampled."""
        front = recorder.front_series()
        if front:
            atomic_write_text(self.out / "front.csv", csv_text(
                ["t [s]", "front x [m]"], np.column_stack([front["t"], front["x"]])))
            self.series["front"] = "front.csv"
        gauge_table = recorder.gauge_series()
        if gauge_table:
            atomic_write_text(self.out / "gauges.csv", csv_text(
                list(gauge_table), np.column_stack(list(gauge_table.values()))))
            self.series["gauges"] = "gauges.csv"
        if self.vtk:
            self.series["paraview"] = "snapshots.pvd"
        bodies = recorder.body_series()
        if bodies:
            buffer = io.BytesIO()
            np.savez(buffer, **bodies)
            atomic_write_bytes(self.out / "bodies.npz", buffer.getvalue())
            self.series["bodies"] = "bodies.npz"

    def finish(self, sim, recorder, wall_time: float, stopped: str | None = None) -> None:
        """The last snapshot (also when the run stopped), the series, and run.json's final
        form ('finished', or 'stopped' with `stopped` saying why)."""
        if not self.snapshots or self.snapshots[-1]["step"] != sim.steps:
            self.write_snapshot(sim, stopped=stopped)
        self.write_series(recorder)
        self.write_record(sim, status="finished" if stopped is None else "stopped",
                          stopped=stopped, wall_time=wall_time)

    def write_record(self, sim, status: str, stopped: str | None = None,
                     wall_time: float | None = None) -> None:
        """run.json as the run stands (`record`)."""
        record = self.record(sim, status, stopped, wall_time)
        atomic_write_text(self.out / "run.json", json.dumps(_jsonable(record), indent=2))

    def record(self, sim, status: str, stopped: str | None = None,
               wall_time: float | None = None) -> dict:
        """What run.json holds as the run stands: 'running' (rewritten at each snapshot), 'finished'
        or 'stopped'. Speed figures count this run's own steps and wall time (a restart's
        steps since its checkpoint); compile_time_s is the first call of each stage less a
        typical later call (Numba's or CuPy's compilation, or loading it from the cache),
        kept out of stage_times_s."""
        import time

        if wall_time is None:
            wall_time = time.perf_counter() - self.wall_start if self.wall_start else 0.0
        steps_run = sim.steps - self.start_steps
        stage_times, compile_time, compile_in_run = sim.timings(since=self.wall_start)
        record = {
            "status": status,
            "case": self.case,
            "case_parameters": self.case_params,
            "parameters": sim.params.as_dict(),
            "dx": sim.params.dx,
            "dim": sim.params.dim,
            "backend": sim.backend_name,
            "backend_reason": sim.backend_reason,
            "precision": sim.backend.precision,
            "device": sim.backend.device,
            "particle_counts": sim.particle_counts,
            "particles_lost": sim.backend.lost,
            "steps": sim.steps,
            "steps_this_run": steps_run,
            "simulated_time": sim.t,
            "wall_time_s": wall_time,
            "ns_per_particle_step": (1e9 * max(0.0, wall_time - compile_in_run)
                                     / max(1, steps_run)
                                     / max(1, sim.particle_counts["total"])),
            "compile_time_s": compile_time,
            "stage_times_s": stage_times,
            "stage_times_clock": (
                "host wall clock around each stage call, less the compilation "
                "(compile_time_s); the GPU backend runs its stages asynchronously, so there "
                "these are the host's times to issue them (device times: "
                "benchmarks/gpu_check.sh)"
            ),
            "stage_plan": sim.plan.as_dict(),
            "domain": [list(map(float, b)) for b in sim.domain],
            "output_interval": self.output_interval,
            "snapshots": self.snapshots,
            "series": dict(self.series),
            "gauges": self.gauges.positions() if self.gauges is not None else {},
            "estimate": self.estimate,
            "restarted_from": getattr(sim, "restarted_from", None),
            "stopped": stopped,
            "versions": versions(),
            "git_commit": git_commit(),
        }
        return record
