"""The run folder under several ranks: rank 0 writes run.json, the snapshots, the series and
the checkpoints.

Every rank runs the same `RunWriter` steps, because the state it writes is gathered by
collectives (twinsph/ranks/backend.py `in_original_order`): each snapshot holds every
particle in scene order, one file, as a one-rank run writes it, and so does each checkpoint
(a run saved on R ranks restarts on any number). With vtk, each rank writes its own
particles as a ParaView piece and rank 0 the .pvtu over them. run.json gains the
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
        """The gathered snapshot (.npz, scene order) by rank 0; with vtk, a .vtu piece of its
        own particles by every rank and the .pvtu over them by rank 0 (twinsph.paraview)."""
        vtk, self.vtk = self.vtk, False  # the .npz as one process writes it, without its .vtu
        try:
            if self.writes:
                path = super().write_snapshot(sim, stopped)
            else:
                path = None
                particles, _ = sim.backend.state()  # the same collectives as rank 0's
                if self.surface and np.isfinite(particles.x).all():
                    surface_flags(sim.backend)
                self.snapshots.append({"index": len(self.snapshots), "t": sim.t,
                                       "step": sim.steps})
        finally:
            self.vtk = vtk
        if self.vtk:
            self._write_pieces(sim)
        return path

    def _write_pieces(self, sim) -> None:
        """snap_NNNNN_rankR.vtu: rank R's own particles with their scene index; rank 0 then
        writes snap_NNNNN.pvtu over the pieces and the .pvd over the .pvtu files."""
        from mpi4py import MPI

        from ..paraview import write_pvd, write_pvtu, write_vtu

        backend, entry = sim.backend, self.snapshots[-1]
        n = backend.n_owned
        fields = {f: getattr(backend.particles, f)[:n] for f in SNAPSHOT_FIELDS}
        fields["index"] = backend.rank[:n]
        finite = self.comm.allreduce(bool(np.isfinite(fields["x"]).all()), op=MPI.LAND)
        if self.surface and finite:
            fields["surface"] = surface_flags(backend)[backend.rank[:n]]
        folder = self.out / "snapshots"
        names = [folder / f"snap_{entry['index']:05d}_rank{r}.vtu" for r in range(self.comm.size)]
        write_vtu(names[self.comm.rank], {"t": sim.t, **fields})
        self.comm.Barrier()  # every piece on disk before the files that list them
        if self.writes:
            pvtu = write_pvtu(folder / f"snap_{entry['index']:05d}.pvtu", names, fields)
            entry["vtk"] = str(pvtu.relative_to(self.out))
            entry["vtk_pieces"] = [str(name.relative_to(self.out)) for name in names]
            write_pvd(self.out / "snapshots.pvd",
                      [(s["t"], self.out / s["vtk"]) for s in self.snapshots])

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
