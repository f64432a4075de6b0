"""The run folder under several ranks: rank 0 writes run.json, the snapshots, the series and
the checkpoints.

Every rank runs the same `RunWriter` steps, because the state it writes is gathered by
collectives (twinsph/ranks/backend.py `in_original_order`): each snapshot holds every
particle in scene order, one file, as a one-rank run writes it, and so does each checkpoint
(a run saved on R ranks restarts on any number). run.json gains the
decomposition (the cuts and the rows each rank holds, at the last table rebuild).
"""

from __future__ import annotations

import json

import numpy as np

from ..atomic import atomic_write_text
from ..output import SNAPSHOT_FIELDS, RunWriter, _jsonable, surface_flags


class RankWriter(RunWriter):
    """RunWriter whose files only rank 0 writes; the other ranks take part in the reads."""

    def __init__(self, out, sim, *args, **kwargs) -> None:
        self.comm = sim.backend.comm
        super().__init__(out, sim, *args, **kwargs)

    @property
    def writes(self) -> bool:
        return self.comm.rank == 0

    def _prepare_folder(self) -> None:
        if self.writes:
            super()._prepare_folder()

    def write_snapshot(self, sim, stopped: str | None = None):
        if self.writes:
            return super().write_snapshot(sim, stopped)
        particles, _ = sim.backend.state()  # the same collectives as rank 0's
        fields = {f: getattr(particles, f) for f in SNAPSHOT_FIELDS}
        if self.surface and np.isfinite(fields["x"]).all():
            surface_flags(sim.backend)
        self.snapshots.append({"index": len(self.snapshots), "t": sim.t, "step": sim.steps})
        return None

    def write_checkpoint(self, sim):
        """checkpoint.npz by rank 0, in the one-process form (twinsph/ranks/backend.py
        `restart_state`): every rank takes part in the gathers."""
        if self.checkpoint_interval is None:
            return None
        if self.writes:
            return super().write_checkpoint(sim)
        sim.backend.state()  # the collectives of write_checkpoint, in its order
        sim.backend.restart_state()
        return None

    def write_series(self, recorder) -> None:
        if self.writes:
            super().write_series(recorder)

    def record(self, sim, status, stopped=None, wall_time=None) -> dict:
        record = super().record(sim, status, stopped, wall_time)
        record["decomposition"] = sim.backend.decomposition()
        return record

    def write_record(self, sim, status, stopped=None, wall_time=None) -> None:
        record = self.record(sim, status, stopped, wall_time)  # a collective: every rank
        if self.writes:
            atomic_write_text(self.out / "run.json", json.dumps(_jsonable(record), indent=2))
