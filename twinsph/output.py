"""Run outputs: snapshots (`snapshots/snap_NNNNN.npz`, optionally `.vtu` beside them and
`snapshots.pvd`), time series and `run.json`."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

from . import __version__
from .atomic import atomic_write_bytes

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
    """Free-surface flags (N,) int8, scene order, of a backend's current state: the
    `find_surface` stage of the backend's own package (twinsph.reference.surface,
    twinsph.gpu.surface), run only when pictures are asked for."""
    import importlib

    module = importlib.import_module(f"twinsph.{backend.name}.surface")
    return module.surface_of_backend(backend)


class RunWriter:
    """Writes a run's snapshots at a fixed simulated-time interval, then its run.json."""

    def __init__(self, out: Path, sim, case: str | None, case_params: dict | None,
                 output_interval: float, checkpoint_interval: float | None = None,
                 vtk: bool = False, surface: bool = False) -> None:
        if not (output_interval > 0):
            raise ValueError(f"output_interval={output_interval!r} is not valid: expected > 0 s")
        self.out = out
        self.case = case
        self.case_params = case_params or {}
        self.output_interval = output_interval
        self.next_output = sim.t
        self.snapshots: list[dict] = []
        if checkpoint_interval is not None and not checkpoint_interval > 0:
            raise ValueError(f"checkpoint_interval={checkpoint_interval!r} is not valid: "
                             "expected > 0 s")
        if checkpoint_interval is not None and not hasattr(sim.backend, "restart_state"):
            raise ValueError(f"checkpoint_interval={checkpoint_interval!r} is not valid on "
                             f"backend={sim.backend_name!r}: it cannot write checkpoints yet "
                             "(the reference can)")
        self.checkpoint_interval = checkpoint_interval
        self.next_checkpoint = sim.t + (checkpoint_interval or np.inf)
        self.vtk = vtk  # a .vtu beside each snapshot, and snapshots.pvd (twinsph.paraview)
        self.surface = surface  # free-surface flags in each snapshot (for pictures)
        (out / "snapshots").mkdir(parents=True, exist_ok=True)

    def write_checkpoint(self, sim) -> Path | None:
        """checkpoint.npz in the run folder (atomic), if checkpoints were asked for."""
        if self.checkpoint_interval is None:
            return None
        from .checkpoint import write_checkpoint

        return write_checkpoint(self.out / "checkpoint.npz", sim)

    def maybe_snapshot(self, sim) -> None:
        if sim.t >= self.next_checkpoint:
            self.write_checkpoint(sim)
            while self.next_checkpoint <= sim.t:
                self.next_checkpoint += self.checkpoint_interval
        if sim.t + 1e-12 * max(1.0, sim.t) < self.next_output:
            return
        self.write_snapshot(sim)
        while self.next_output <= sim.t:
            self.next_output += self.output_interval

    def write_snapshot(self, sim) -> Path:
        particles, _ = sim.backend.state()
        index = len(self.snapshots)
        path = self.out / "snapshots" / f"snap_{index:05d}.npz"
        import io

        fields = {f: getattr(particles, f) for f in SNAPSHOT_FIELDS}
        if self.surface:
            fields["surface"] = surface_flags(sim.backend)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, t=sim.t, step=sim.steps, **fields)
        atomic_write_bytes(path, buffer.getvalue())
        entry = {"index": index, "t": sim.t, "step": sim.steps,
                 "file": str(path.relative_to(self.out))}
        if self.vtk:
            from .paraview import vtu_path_of, write_pvd, write_vtu

            vtu = write_vtu(vtu_path_of(path), {"t": sim.t, **fields})
            entry["vtk"] = str(vtu.relative_to(self.out))
        self.snapshots.append(entry)
        if self.vtk:  # rewritten each time, so that a stopped run opens in ParaView too
            write_pvd(self.out / "snapshots.pvd",
                      [(s["t"], self.out / s["vtk"]) for s in self.snapshots])
        return path

    def finish(self, sim, recorder, wall_time: float, stopped: str | None = None) -> None:
        if not self.snapshots or self.snapshots[-1]["step"] != sim.steps:
            if stopped is None:
                self.write_snapshot(sim)
        series = {}
        front = recorder.front_series()
        if front:
            np.savetxt(self.out / "front.csv", np.column_stack([front["t"], front["x"]]),
                       delimiter=",", header="t [s],front x [m]", comments="")
            series["front"] = "front.csv"
        gauge_table = recorder.gauge_series()
        if gauge_table:
            np.savetxt(self.out / "gauges.csv", np.column_stack(list(gauge_table.values())),
                       delimiter=",", header=",".join(gauge_table), comments="")
            series["gauges"] = "gauges.csv"
        if self.vtk:
            series["paraview"] = "snapshots.pvd"
        bodies = recorder.body_series()
        if bodies:
            import io

            buffer = io.BytesIO()
            np.savez(buffer, **bodies)
            atomic_write_bytes(self.out / "bodies.npz", buffer.getvalue())
            series["bodies"] = "bodies.npz"
        record = {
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
            "particles_lost": getattr(sim.backend, "lost", 0),
            "steps": sim.steps,
            "simulated_time": sim.t,
            "wall_time_s": wall_time,
            "ns_per_particle_step": (1e9 * wall_time / max(1, sim.steps)
                                     / max(1, sim.particle_counts["total"])),
            "stage_times_s": sim.stage_times,
            "stage_times_clock": (
                "host wall clock around each stage call; the GPU backend runs its stages "
                "asynchronously, so there these are the host's times to issue them "
                "(device times: benchmarks/gpu_check.sh)"
            ),
            "stage_plan": sim.plan.as_dict(),
            "domain": [list(map(float, b)) for b in sim.domain],
            "output_interval": self.output_interval,
            "snapshots": self.snapshots,
            "series": series,
            "stopped": stopped,
            "versions": versions(),
            "git_commit": git_commit(),
        }
        text = json.dumps(_jsonable(record), indent=2)
        atomic_write_bytes(self.out / "run.json", text.encode())
