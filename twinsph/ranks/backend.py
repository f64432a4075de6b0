"""The rank backend: the multi-core backend's stages over one slab's particles and its halo.

Each rank holds its own particles (the owned rows, 0..n_owned-1) and, after them, halo copies
of the particles its pair sums read (twinsph/ranks/halo.py). The stages of twinsph.cpu run
their loops over the owned rows only: the halo rows get no rates, are never advected and
are never checked; they are overwritten by their owners' values before every pair pass
that follows a change (`refresh_halo`). At every table rebuild the cuts are chosen again
(twinsph/ranks/decomposition.py), the particles whose column now lies in another slab
migrate there with every row they carry, and the halo is chosen again.

Every cell's list runs in ascending global particle index (`link_in_rank_order` over the
rows sorted by index), as the serial tables' lists do, and every particle's sum walks the
same cells in the same order, so each rate equals the one-rank run's to the bit; the time
step is the minimum over the ranks (exact), and so are the table-skin decisions (maximum
displacement). Global read-outs (the state, the rates, the faults, the front) are
collectives: every rank runs the same driver and calls them at the same steps.

Bodies: every rank holds every body's state and moves it the same way, from force and
torque sums over the body particles of all ranks in global index order (`move_body`).
Checkpoints are gathered into the one-process form (`restart_state`), so a run saved on R
ranks restarts on any number (`restore`). Not here yet: the GPU.
"""

from __future__ import annotations

import numpy as np

from ..cpu import loops
from ..cpu.backend import _BODY_PARTICLE_FIELDS, _PARTICLE_FIELDS, ParallelBackend, balanced_blocks
from ..faults import NO_FAULT
from ..grid import keeps_table, rebuilds_early
from ..particles import BODY, LOST
from ..reference.advect import FORCES_ONLY, NONE_FAR, PHASES, fluid_time_step, time_step
from ..reference.body import BodyFrames, BodyParticles, body_time_step, move_body
from ..reference.periodic import wrap_into_box
from ..reference.table import largest_displacement, table_pairs
from ..reference.watch import first_fault
from . import halo
from .decomposition import (
    Slabs,
    balanced_slabs,
    columns_of,
    cut_axis,
    turned_axis,
    working_counts,
    working_extent,
)
from .transport import exchange_counts, send_rows

#: The backend's own per-row arrays (beyond the particles' fields), in the order they travel.
_OWN_ROW_FIELDS = ("drho", "acc", "contact_acc", "visc_max", "n_fluid_neighbours", "x_start",
                   "v_start", "rho_start", "rank")


class RankBackend(ParallelBackend):
    """ParallelBackend over one rank's slab: `comm` an mpi4py communicator; `name` the
    backend asked for ('parallel', or 'reference': the same loops on one thread a rank)."""

    def __init__(self, particles, bodies, params, plan, domain, precision=None,
                 comm=None, name: str = "parallel", threads: int | None = None) -> None:
        super().__init__(particles, bodies, params, plan, domain, precision, threads=threads)
        self.name = name
        self.comm = comm
        self.fault_place = ""
        self.axis = cut_axis(self.grid)
        # the first slabs from the whole scene, which every rank holds: keep the own rows
        kind = self.particles.kind
        column = columns_of(self.particles.x, self.grid, self.axis)
        self.slabs = self._slabs_of(working_counts(column, kind, self.grid.shape[self.axis]))
        self._take_rows(np.flatnonzero(self.slabs.owner_of(column) == comm.rank))
        self.n_owned = self.particles.n
        self.halo_sent = [np.empty(0, np.int64)] * comm.size
        self.halo_counts = np.zeros(comm.size, np.int64)
        self.halo_fresh = False
        self.migrated = 0  # particles that changed rank at table rebuilds, over all ranks
        self._set_blocks()
        self.device = (f"CPU, rank {comm.rank} of {comm.size}: {self.workers} of "
                       f"{self.threads} threads (Numba, nogil)")

    # ------------------------------------------------------------------ the rows
    def _row_arrays(self) -> dict[str, tuple[object, str]]:
        """Every per-row array: name -> (holder, attribute)."""
        rows = {f: (self.particles, f) for f in _PARTICLE_FIELDS}
        rows |= {f: (self.bodies, f) for f in _BODY_PARTICLE_FIELDS}
        rows |= {f: (self, f) for f in _OWN_ROW_FIELDS}
        if self.phys.use_shifting:  # else a (1, d) placeholder
            rows["shift"] = (self, "shift")
        if self.x_built is not None:
            rows["x_built"] = (self, "x_built")
        rows["cell_of"] = (self, "cell_of")
        rows["next_in_cell"] = (self, "next_in_cell")
        return rows

    def _take_rows(self, index: np.ndarray) -> None:
        """Keep only the rows `index`, in that order."""
        for holder, attribute in self._row_arrays().values():
            setattr(holder, attribute, np.take(getattr(holder, attribute), index, axis=0))

    def _append_rows(self, received: dict[str, np.ndarray], count: int) -> None:
        """Append `count` rows: the arrays in `received` by name, zeros for the others."""
        for name, (holder, attribute) in self._row_arrays().items():
            array = getattr(holder, attribute)
            extra = received.get(name)
            if extra is None:
                extra = np.zeros((count, *array.shape[1:]), array.dtype)
            setattr(holder, attribute, np.concatenate((array, extra)))

    def _send(self, names, rows_to) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The rows `rows_to` of the arrays `names`, sent to every rank: what came here,
        by name, and (R,) how many rows came from each rank."""
        rows = self._row_arrays()
        arrays = [getattr(*rows[name]) for name in names]
        counts = exchange_counts(self.comm, np.array([len(r) for r in rows_to]))
        counts[self.comm.rank] = 0
        incoming = send_rows(self.comm, arrays, rows_to, counts)
        return dict(zip(names, incoming, strict=True)), counts

    def _set_blocks(self) -> None:
        """The threads' blocks over the owned rows only (halo rows get no work)."""
        kind = self.particles.kind[:self.n_owned]
        self.workers = self.workers_for(kind)
        self.blocks = balanced_blocks(kind, self.workers)
        self.even_blocks = np.linspace(0, self.n_owned, self.workers + 1).astype(np.int64)

    def _slabs_of(self, counts: np.ndarray) -> Slabs:
        return balanced_slabs(counts, self.comm.size, self.axis,
                              bool(self.grid.periodic[self.axis]))

    # ------------------------------------------------------------------ the table
    def table_is_kept(self) -> bool:
        """The serial rule (ReferenceBackend.table_is_kept) on the largest displacement
        over every rank, so that all ranks rebuild at the same calls."""
        if self.x_built is None or self.table_builds == 0:
            return False
        last, before = self.moved
        if rebuilds_early(last, before, self.params.skin):
            return False
        n, pt = self.n_owned, self.particles
        moved = largest_displacement(pt.x[:n], self.x_built[:n], pt.kind[:n], self.grid)
        moved = self.comm.allreduce(moved if np.isfinite(moved) else np.inf, op=_max())
        if not keeps_table(moved, self.params.skin):
            return False
        self.moved = (moved, last)
        return True

    def rebuild_table(self) -> None:
        """New cuts, migration, a new halo, then the lists of every local row."""
        for holder, attribute in self._row_arrays().values():  # the old halo goes
            setattr(holder, attribute, getattr(holder, attribute)[:self.n_owned])
        pt = self.particles
        if self.grid.periodic.any():
            wrap_into_box(pt.x, self.grid.periodic, self.grid.lo, self.grid.box_length)
        self._hash_rows()
        outside = (self.cell_of < 0) & (pt.kind != LOST)
        dropped = 0
        if outside.any() and self.params.on_leave == "drop":
            pt.kind[outside] = LOST
            dropped = int(np.count_nonzero(outside))
        self.lost += self.comm.allreduce(dropped)
        self._migrate()
        if self.reorder_interval and self.table_builds % self.reorder_interval == 0:
            self._reorder_owned()
        self._build_halo()
        self._hash_rows()
        self.slot_of = np.argsort(self.rank, kind="stable")  # rows in ascending index
        loops.link_in_rank_order(self.particles.kind, self.head, self.next_in_cell,
                                 self.cell_of, self.slot_of)
        self._set_blocks()
        self.halo_fresh = True

    def _hash_rows(self) -> None:
        pt = self.particles
        bounds = np.array([0, pt.n], np.int64)
        self.run_blocks(loops.hash_block, bounds, pt.x, pt.kind, self.grid, self.cell_of)

    def _columns(self) -> np.ndarray:
        return columns_of(self.particles.x, self.grid, self.axis)

    def _migrate(self) -> None:
        """The axis and the cuts from the extent and counts over every rank; rows whose
        column is now another rank's go there with all they carry (a particle outside the
        grid, or lost, stays)."""
        pt, me = self.particles, self.comm.rank
        lo, hi = working_extent(pt.x, pt.kind)
        bounds = np.concatenate((-lo, hi))  # one maximum gives both
        self.comm.Allreduce(bounds.copy(), bounds, op=_max())
        lo, hi = -bounds[:len(lo)], bounds[len(lo):]
        self.axis = turned_axis(lo, hi, self.axis)
        column = self._columns()
        counts = working_counts(column, pt.kind, self.grid.shape[self.axis])
        self.comm.Allreduce(counts.copy(), counts, op=_sum())
        self.slabs = self._slabs_of(counts)
        owner = self.slabs.owner_of(column)
        owner[self.cell_of < 0] = me
        rows_to = [np.flatnonzero(owner == s) for s in range(self.comm.size)]
        names = [name for name in self._row_arrays() if name not in ("cell_of", "next_in_cell")]
        received, counts = self._send(names, rows_to)
        self.migrated += self.comm.allreduce(int(counts.sum()))
        if len(rows_to[me]) == self.n_owned and counts.sum() == 0:
            return  # none left, none came: the rows stay as they are
        self._take_rows(rows_to[me])
        self._append_rows(received, int(counts.sum()))
        self.n_owned = self.particles.n
        self._hash_rows()

    def _reorder_owned(self) -> None:
        """The owned rows in the order of their cells, ties by index (cpu/backend.py
        `reorder`: neighbours near each other in memory); the lists do not depend on it."""
        cell = np.where(self.cell_of < 0, np.iinfo(np.int64).max, self.cell_of)
        self._take_rows(np.lexsort((self.rank, cell)))

    def _build_halo(self) -> None:
        """Copies of the rows within the stencil's reach of each other slab, sent there."""
        column = self._columns()
        listed = (self.cell_of >= 0) & (self.particles.kind != LOST)
        self.halo_sent = halo.rows_to(self.slabs, column, listed, self.grid.reach,
                                      self.comm.rank)
        names = (*_PARTICLE_FIELDS, *_BODY_PARTICLE_FIELDS, "rho_start", "rank")
        received, self.halo_counts = self._send(names, self.halo_sent)
        self._append_rows(received, int(self.halo_counts.sum()))

    def refresh_halo(self) -> None:
        """The halo rows brought up to their owners' state, if a stage changed it."""
        if self.halo_fresh:
            return
        rows = self._row_arrays()
        names = halo.REFRESHED + (halo.TURNING if self.plan.has_bodies else ())
        fields = {name: getattr(*rows[name]) for name in names}
        halo.refresh(self.comm, fields, self.n_owned, self.halo_sent, self.halo_counts)
        self.halo_fresh = True

    # ------------------------------------------------------------------ stages
    def density_stage(self, state, table, phys, density_step, rates) -> None:
        self.refresh_halo()
        self.run_blocks(loops.density_block, self.blocks, state, table, phys, rates,
                        scratch=True)
        self.run_blocks(loops.update_block, self.even_blocks, state, table, phys, density_step,
                        rates)
        self.halo_fresh = False
        self.wall_pressures(state, table, phys)

    def wall_pressures(self, state, table, phys) -> None:
        """The walls' and bodies' pressure extrapolated from the fluid (boundary 'adami'),
        from the fluid's pressures just computed, the halo's among them."""
        if phys.adami:
            self.refresh_halo()
            self.run_blocks(loops.wall_pressure_block, self.even_blocks, state, table, phys,
                            scratch=True)
            self.halo_fresh = False

    def force_stage(self, state, frames, table, phys, rates) -> None:
        self.refresh_halo()
        super().force_stage(state, frames, table, phys, rates)

    def pressure_stage(self, state, table, phys) -> None:
        self.run_blocks(loops.pressure_block, self.even_blocks, state, table, phys)
        self.halo_fresh = False
        self.wall_pressures(state, table, phys)

    def advect_stage(self, phase, dt, damping, max_move, motion, start, rank, phys) -> int:
        if phase == FORCES_ONLY:
            return -1
        self.halo_fresh = False
        n = self.n_owned
        if len(self.even_blocks) == 2:  # one block: the reference's loop over the own rows
            own = [array[:n] if array.shape[0] == self.particles.n else array
                   for array in motion]
            return loops.advect_all(phase, dt, damping, max_move, type(motion)(*own),
                                    type(start)(*(array[:n] for array in start)), rank[:n],
                                    phys)
        far = min(self.run_blocks(loops.advect_block, self.even_blocks, phase, dt, damping,
                                  max_move, motion, start, rank, phys))
        return int(far) if far != NONE_FAR else -1

    def move_body(self, phase: str, dt: float) -> None:
        """Every rank moves every body the same way: the body particles of all ranks are
        gathered in global index order, so that the force and torque sums run in the
        serial order (reference/body.py body_force_torque), then each rank keeps its own
        body particles' new places and frames."""
        n, pt, bd = self.n_owned, self.particles, self.bodies
        mine = np.flatnonzero(pt.kind[:n] == BODY)
        fields = {"x": pt.x, "v": pt.v, "m": pt.m, "acc": self.acc,
                  "contact_acc": self.contact_acc, "kind": pt.kind, "body_id": pt.body_id,
                  "normal": pt.normal, "tangent1": pt.tangent1, "tangent2": pt.tangent2,
                  "offset": bd.offset, "offset_normal": bd.offset_normal,
                  "offset_tangent1": bd.offset_tangent1, "offset_tangent2": bd.offset_tangent2}
        pieces = self.comm.allgather((self.rank[mine], {k: a[mine] for k, a in fields.items()}))
        order = np.argsort(np.concatenate([index for index, _ in pieces]), kind="stable")
        every = {k: np.concatenate([rows[k] for _, rows in pieces])[order] for k in fields}
        particles = BodyParticles(*(every[k] for k in BodyParticles._fields))
        frames = BodyFrames(every["offset"], every["offset_normal"], every["offset_tangent1"],
                            every["offset_tangent2"])
        move_body(PHASES[phase], dt, particles, self.body_motion(), frames, self.body_loads(),
                  self.phys.gravity, self.body_start)
        first = sum(len(index) for index, _ in pieces[:self.comm.rank])
        where = np.argsort(order)[first:first + len(mine)]  # my rows among the sorted
        for name in ("x", "v", "normal", "tangent1", "tangent2"):
            fields[name][mine] = every[name][where]
        self.halo_fresh = False

    def find_surface(self) -> np.ndarray:
        self.refresh_halo()
        return super().find_surface()

    # ------------------------------------------------------------------ the driver's view
    def time_step(self) -> float:
        """The serial dt: the largest acceleration and viscous speed over every rank; the
        bodies' limit from their loads, the same on every rank."""
        n = self.n_owned
        dt_f, dt_cv = fluid_time_step(self.acc[:n], self.visc_max[:n],
                                      self.particles.kind[:n], self.phys)
        steps = np.array([dt_f, dt_cv])
        self.comm.Allreduce(steps.copy(), steps, op=_min())
        dt_f, dt_cv = float(steps[0]), float(steps[1])
        dt_body = np.inf
        if self.plan.has_bodies:
            dt_body = body_time_step(self.body_motion(), self.body_loads(), self.phys.gravity,
                                     self.bodies.radius, self.phys.h)
        return time_step(dt_f, dt_cv, dt_body, self.phys)

    def check(self) -> tuple[int, int]:
        """The serial rule over every rank: the fault of the lowest particle index, then the
        lowest code; `fault_place` names the rank that found it."""
        n, pt = self.n_owned, self.particles
        code, slot = first_fault(pt.x[:n], pt.v[:n], pt.rho[:n], pt.kind[:n], self.cell_of[:n],
                                 self.params.rho0, self.params.density_band, self.rank[:n])
        faults = [(int(self.rank[slot]), int(code))] if code != NO_FAULT else []
        if self.fault[0] != NO_FAULT:
            faults.append((self.fault[1], self.fault[0]))
        mine = min(faults) if faults else None
        found = [(f, r) for r, f in enumerate(self.comm.allgather(mine)) if f is not None]
        if found:
            (particle, code), where = min(found)
            self.fault = (code, particle)
            self.fault_place = f"found on rank {where} of {self.comm.size}"
        return self.fault

    def in_original_order(self, array: np.ndarray) -> np.ndarray:
        """The owned rows of a per-row array from every rank, in global particle order."""
        n = self.n_owned
        pieces = self.comm.allgather((self.rank[:n], array[:n]))
        total = sum(len(index) for index, _ in pieces)
        out = np.empty((total, *array.shape[1:]), array.dtype)
        for index, values in pieces:
            out[index] = values
        return out

    def front_position(self) -> float:
        n, pt = self.n_owned, self.particles
        held = (pt.kind[:n] == 0) & (self.n_fluid_neighbours[:n] >= 3)
        front = float(pt.x[:n][held, 0].max()) if held.any() else -np.inf
        front = self.comm.allreduce(front, op=_max())
        return front if np.isfinite(front) else float("nan")

    def neighbour_pairs(self) -> np.ndarray:
        pt = self.particles
        pairs = table_pairs(pt.x, self.grid, self.head, self.next_in_cell, self.cell_of)
        pairs = self.rank[pairs[pairs[:, 0] < self.n_owned]]
        return np.concatenate(self.comm.allgather(pairs))

    def decomposition(self) -> dict:
        """The slabs and the rows each rank holds (for run.json; a collective)."""
        owned = np.array(self.comm.allgather(self.n_owned))
        halos = np.array(self.comm.allgather(self.particles.n - self.n_owned))
        record = self.slabs.as_dict(owned, halos, float(self.grid.cell_size[self.axis]),
                                    float(self.grid.lo[self.axis]))
        bodies = self.comm.allgather(int(np.count_nonzero(self.particles.kind[:self.n_owned]
                                                          == BODY)))
        return record | {"body_particles": bodies, "migrated_particles": self.migrated,
                         "table_builds": self.table_builds}

    def restart_state(self) -> dict[str, np.ndarray]:
        """The one-process restart state (cpu/backend.py), every per-row array gathered from
        the ranks in global particle order (a collective): the checkpoint rank 0 writes is
        the one a one-rank run writes, so it restarts on any number of ranks."""
        return super().restart_state()

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        """Load a checkpoint's restart state (scene order, any rank count wrote it): the
        table and the cuts of the positions the table was built from, then this rank's rows
        of each saved array (halo rows included) by their global index."""
        if self.x_built is not None and "x_built" in saved:
            now = self.in_original_order(self.particles.x)
            self.particles.x[...] = saved["x_built"][self.rank]
            self.build_table()  # the cuts, the migration and the halo of then
            self.particles.x[...] = now[self.rank]
            self.moved = tuple(float(m) for m in saved["table_moved"])
            self.halo_fresh = False
        else:
            self.build_table()
        for name in self._restart_fields():
            if name not in saved:
                raise ValueError(f"checkpoint has no field {name!r}: it was not written by "
                                 f"a {self.params.integrator!r} run")
            target, values = getattr(self, name), saved[name]
            per_row = target.shape[0] == self.particles.n
            expected = ((int(self.comm.allreduce(self.n_owned)), *target.shape[1:]) if per_row
                        else target.shape)
            if values.shape != expected:
                raise ValueError(f"checkpoint field {name!r} has shape {values.shape}, "
                                 f"expected {expected}")
            target[...] = values[self.rank] if per_row else values
        self.lost = int(saved["lost"])


def _max():
    from mpi4py import MPI

    return MPI.MAX


def _min():
    from mpi4py import MPI

    return MPI.MIN


def _sum():
    from mpi4py import MPI

    return MPI.SUM
