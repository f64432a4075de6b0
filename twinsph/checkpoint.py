"""Checkpoints: everything a run needs to go on, written atomically, read back with checks.

A checkpoint (`.npz`) holds the particles and bodies, the backend's restart state (the last
evaluation's rates, so that velocity Verlet's first kick of the next step is the one the
uninterrupted run would make), the clock, the step size and the step count, the resolved
parameters and the domain. It is written to a temporary file and renamed over the old one,
so a crash mid-write leaves the previous checkpoint intact.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import fields
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes
from .particles import Bodies, Particles
from .scene import Parameters

FORMAT = "twinsph-checkpoint-1"


def write_checkpoint(path: Path, sim) -> Path:
    """Write `sim`'s state to `path` atomically; returns the path."""
    if not hasattr(sim.backend, "restart_state"):
        raise ValueError(f"backend={sim.backend_name!r} cannot write checkpoints yet")
    particles, bodies = sim.backend.state()
    arrays = {f"particles.{f.name}": getattr(particles, f.name) for f in fields(particles)}
    arrays |= {f"bodies.{f.name}": getattr(bodies, f.name) for f in fields(bodies)}
    arrays |= {f"backend.{k}": v for k, v in sim.backend.restart_state().items()}
    meta = {
        "format": FORMAT,
        "t": float(sim._clock),
        "dt": float(sim._dt),
        "steps": sim.steps,
        "backend": sim.backend_name,
        "precision": sim.backend.precision,
        "parameters": {k: getattr(sim.params, k) for k in Parameters.__dataclass_fields__},
        "domain": [np.asarray(b, float).tolist() for b in sim.domain],
        "stage_times": sim.stage_times,
    }
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(meta)), **arrays)
    atomic_write_bytes(Path(path), buffer.getvalue())
    return Path(path)


def read_checkpoint(path: Path) -> dict:
    """The checkpoint at `path` as {meta, particles, bodies, backend}; a truncated, foreign or
    damaged file raises ValueError saying so."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            content = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise ValueError(f"checkpoint {str(path)!r} is not valid: no such file") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as error:
        raise ValueError(f"checkpoint {str(path)!r} is not valid: it is truncated or not a "
                         f"twinsph checkpoint ({type(error).__name__}: {error})") from None
    try:
        meta = json.loads(str(content.pop("meta")))
    except (KeyError, json.JSONDecodeError):
        raise ValueError(f"checkpoint {str(path)!r} is not valid: no twinsph header") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"checkpoint {str(path)!r} is not valid: format "
                         f"{meta.get('format')!r}, expected {FORMAT!r}")
    groups: dict[str, dict] = {"particles": {}, "bodies": {}, "backend": {}}
    for key, value in content.items():
        group, _, name = key.partition(".")
        groups.setdefault(group, {})[name] = value
    missing = [f.name for f in fields(Particles) if f.name not in groups["particles"]]
    missing += [f.name for f in fields(Bodies) if f.name not in groups["bodies"]]
    if missing:
        raise ValueError(f"checkpoint {str(path)!r} is not valid: missing {missing}")
    params = meta["parameters"]
    for key in ("gravity", "periodic"):
        params[key] = tuple(params[key])
    if params["domain"] is not None:
        params["domain"] = tuple(tuple(b) for b in params["domain"])
    return {
        "meta": meta,
        "params": Parameters(**params),
        "particles": Particles(**groups["particles"]),
        "bodies": Bodies(**groups["bodies"]),
        "backend": groups["backend"],
    }
