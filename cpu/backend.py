"""The multi-core CPU backend ('parallel'): the reference's stages on several threads, for
users without an NVIDIA card, with the reference's results to the bit.

There is no second copy of the physics: the loops of cpu/loops.py run the reference's own
per-particle functions over blocks of particles, one block a thread (a pool of Python
threads, each running a Numba loop compiled with nogil). The pair stages' blocks are
contiguous index ranges holding equal numbers of particles that take part in the pair
stages (fluid and body particles; walls do no work as the particle a). Every few table
builds the particles are re-stored in cell order (`ParallelBackend.reorder`), so that a
thread's neighbours stay near each other in memory however the flow mixes them; the linked
lists keep the original index order, so the sums, and the results, do not change. The other
stages (move_body, the time step and the watch) are O(N) and light; they run serially, as
in the reference. The per-body force and torque sums stay in `move_body`, serial, in
particle order.

Threads: `threads=` here, else Numba's current count (`numba.set_num_threads`, or the
environment variable NUMBA_NUM_THREADS; by default every core). A thread takes a block only
where it gets at least `ParallelBackend.min_busy_per_thread` working particles: handing
blocks to threads and waiting for them, several times a step, costs a small scene more than
the second core gains it (docs/decisions.md, *Small scenes on one thread*), so the README's
1,127-particle dam break runs its stages in the calling thread, one block each.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import fields

import numba
import numpy as np

from ..particles import BODY, FLUID, Bodies, Particles
from ..reference.advect import FORCES_ONLY, NONE_FAR
from ..reference.backend import ReferenceBackend
from ..reference.periodic import wrap_into_box
from ..reference.table import new_scratch
from ..reference.watch import drop_outside
from . import loops


def balanced_blocks(kind: np.ndarray, n_blocks: int) -> np.ndarray:
    """(n_blocks + 1,) bounds of contiguous index blocks holding equal numbers of fluid and
    body particles (the ones the pair stages do work for)."""
    busy = np.cumsum((kind == FLUID) | (kind == BODY))
    total = int(busy[-1]) if busy.size else 0
    targets = (np.arange(1, n_blocks) * total) // n_blocks
    inner = np.searchsorted(busy, targets, side="right")
    return np.concatenate(([0], inner, [kind.shape[0]])).astype(np.int64)


class ParallelBackend(ReferenceBackend):
    """ReferenceBackend with the two pair stages on several threads, and the particles
    stored in cell order; results identical to the reference's, bit for bit.

    Every `reorder_interval` table builds the particles are re-stored in the order of their
    cells (ties by original index), so that the neighbours a thread reads lie near each
    other in memory: once a flow has mixed the particles, the passes read memory at random
    and slow down several times (docs/decisions.md, *Reordering the particles by cell*). The lists
    are linked in ascending original index (cpu/loops.py `build_table_in_rank_order`), so
    every sum keeps the reference's order.
    Body particles keep their slots, so `move_body` sums them in the reference's order.
    `self.rank[slot]` is the original index of the particle in a slot; everything the driver
    reads (state, derivatives, neighbour counts and pairs, faults) is in original order.
    """

    name = "parallel"
    #: the fewest fluid and body particles a thread's block holds (module docstring)
    min_busy_per_thread = 4000

    def __init__(self, particles, bodies, params, plan, domain, precision=None,
                 threads: int | None = None, reorder_interval: int = 20) -> None:
        super().__init__(particles, bodies, params, plan, domain, precision)
        available = numba.config.NUMBA_NUM_THREADS
        if threads is None:
            threads = numba.get_num_threads()
        if not (isinstance(threads, int) and 1 <= threads <= available):
            raise ValueError(f"threads={threads!r} is not valid: expected an integer from 1 "
                             f"to {available} (NUMBA_NUM_THREADS)")
        if not (isinstance(reorder_interval, int) and reorder_interval >= 0):
            raise ValueError(f"reorder_interval={reorder_interval!r} is not valid: expected "
                             "an integer >= 0 (table builds between reorders; 0: never)")
        self.threads = threads
        self.reorder_interval = reorder_interval
        self.workers = self.workers_for(self.particles.kind)
        self.device = f"CPU, {self.workers} of {threads} threads (Numba, nogil)"
        self.blocks = balanced_blocks(self.particles.kind, self.workers)
        self.even_blocks = np.linspace(0, self.particles.n, self.workers + 1).astype(np.int64)
        self.slot_of = np.arange(self.particles.n, dtype=np.int64)  # inverse of rank
        self.pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        self.scratch = []  # a walk's working arrays (reference/arrays.py Scratch), per block

    def workers_for(self, kind: np.ndarray) -> int:
        """Threads the stages use: `threads`, fewer where a block would hold fewer than
        `min_busy_per_thread` fluid and body particles; at least 1."""
        busy = int(np.count_nonzero((kind == FLUID) | (kind == BODY)))
        return max(1, min(self.threads, busy // max(1, self.min_busy_per_thread)))

    # ------------------------------------------------------------------ storage order
    def _per_particle_arrays(self):
        """Every array with one row per storage slot, to be permuted together."""
        arrays = [getattr(self.particles, f) for f in _PARTICLE_FIELDS]
        arrays += [getattr(self.bodies, f) for f in _BODY_PARTICLE_FIELDS]
        arrays += [self.drho, self.acc, self.contact_acc, self.visc_max,
                   self.n_fluid_neighbours, self.x_start, self.v_start, self.rho_start,
                   self.cell_of]
        if self.shift.shape[0] == self.particles.n:
            arrays.append(self.shift)
        if self.v_visc.shape[0] == self.particles.n:
            arrays.append(self.v_visc)
        if self.x_built is not None:
            arrays.append(self.x_built)
        return arrays

    def reorder(self) -> None:
        """Re-store the particles in the order of their cells at the last build (ties by
        original index; particles outside the grid last); body particles stay put."""
        kind = self.particles.kind
        movable = np.flatnonzero(kind != BODY)
        cell = self.cell_of[movable]
        cell = np.where(cell < 0, np.iinfo(np.int64).max, cell)
        source = np.arange(kind.shape[0])  # new slot s takes the particle of slot source[s]
        source[movable] = movable[np.lexsort((self.rank[movable], cell))]
        for array in self._per_particle_arrays():
            # np.take: 3x faster than array[source] on 25 arrays
            array[...] = np.take(array, source, axis=0)
        self.rank = self.rank[source]
        self.slot_of[self.rank] = np.arange(kind.shape[0])
        self.blocks = balanced_blocks(kind, self.workers)

    def in_original_order(self, array: np.ndarray) -> np.ndarray:
        """A copy of a per-slot array with its rows in original particle order."""
        return array[self.slot_of]

    # ------------------------------------------------------------------ stages
    def run_blocks(self, loop, bounds, *args, scratch: bool = False) -> list:
        """loop(bounds[j], bounds[j + 1], *args) for every block j, one block a thread (the
        loops of cpu/loops.py release the GIL), a single block in the calling thread; with
        `scratch`, block j's working arrays are the last argument. Their results in block
        order."""
        n_blocks = len(bounds) - 1
        while scratch and len(self.scratch) < n_blocks:
            self.scratch.append(new_scratch(self.particles.dim))
        calls = [(int(bounds[j]), int(bounds[j + 1]), *args,
                  *((self.scratch[j],) if scratch else ())) for j in range(n_blocks)]
        if n_blocks == 1 or self.pool is None:
            return [loop(*call) for call in calls]
        return list(self.pool.map(lambda call: loop(*call), calls))

    def rebuild_table(self) -> None:
        builds = self.table_builds
        if self.reorder_interval and builds and builds % self.reorder_interval == 0:
            self.reorder()
        pt = self.particles
        if self.grid.periodic.any():
            wrap_into_box(pt.x, self.grid.periodic, self.grid.lo, self.grid.box_length)
        self.run_blocks(loops.hash_block, self.even_blocks, pt.x, pt.kind, self.grid,
                        self.cell_of)
        outside = loops.link_in_rank_order(pt.kind, self.head, self.next_in_cell, self.cell_of,
                                           self.slot_of)
        if outside and self.params.on_leave == "drop":
            dropped = drop_outside(pt.x, pt.v, pt.kind, self.cell_of)
            if dropped:  # dropped particles no longer take work
                self.lost += dropped
                self.blocks = balanced_blocks(pt.kind, self.workers)

    # the stages: cpu/loops.py's blocks of the reference's per-particle functions, the
    # pair sums over `blocks` (equal work), the per-particle updates over `even_blocks`
    def density_stage(self, state, table, phys, density_step, rates) -> None:
        self.run_blocks(loops.density_block, self.blocks, state, table, phys, rates,
                        scratch=True)
        self.run_blocks(loops.update_block, self.even_blocks, state, table, phys, density_step,
                        rates)
        if phys.adami or phys.pressure_bodies:  # as the reference's stages
            self.run_blocks(loops.wall_pressure_block, self.even_blocks, state, table, phys,
                            scratch=True)

    def force_stage(self, state, frames, table, phys, rates) -> None:
        self.run_blocks(loops.force_block, self.blocks, state, frames, table, phys, rates,
                        scratch=True)

    def pressure_stage(self, state, table, phys) -> None:
        self.run_blocks(loops.pressure_block, self.even_blocks, state, table, phys)
        if phys.adami or phys.pressure_bodies:  # as the reference's stages
            self.run_blocks(loops.wall_pressure_block, self.even_blocks, state, table, phys,
                            scratch=True)

    def advect_stage(self, phase, dt, damping, max_move, motion, start, rank, phys) -> int:
        if phase == FORCES_ONLY:
            return -1
        if len(self.even_blocks) == 2:  # one block: the reference's loop, a third the time
            return loops.advect_all(phase, dt, damping, max_move, motion, start, rank, phys)
        far = min(self.run_blocks(loops.advect_block, self.even_blocks, phase, dt, damping,
                                  max_move, motion, start, rank, phys))
        return int(far) if far != NONE_FAR else -1

    # ------------------------------------------------------------------ the driver's view
    def state(self) -> tuple[Particles, Bodies]:
        particles = Particles(**{f: self.in_original_order(getattr(self.particles, f))
                                 for f in _PARTICLE_FIELDS})
        return particles, self.bodies_state()

    def bodies_state(self) -> Bodies:
        bodies = self.bodies.copy()
        for f in _BODY_PARTICLE_FIELDS:
            setattr(bodies, f, self.in_original_order(getattr(bodies, f)))
        return bodies

    def fluid_neighbour_counts(self) -> np.ndarray:
        return self.in_original_order(self.n_fluid_neighbours)

    def find_surface(self) -> np.ndarray:
        return self.in_original_order(super().find_surface())

    def derivatives(self) -> dict[str, np.ndarray]:
        return {k: self.in_original_order(v) for k, v in super().derivatives().items()}

    def restart_state(self) -> dict[str, np.ndarray]:
        saved = super().restart_state()  # in storage order: put back in the reference's
        names = (*self._restart_fields(), *(("x_built",) if "x_built" in saved else ()))
        for name in names:
            if saved[name].shape[0] == self.particles.n:  # not a (1, d) placeholder
                saved[name] = self.in_original_order(saved[name])
        return saved

    def neighbour_pairs(self) -> np.ndarray:
        return self.rank[super().neighbour_pairs()]


_PARTICLE_FIELDS = tuple(f.name for f in fields(Particles))
_BODY_PARTICLE_FIELDS = ("offset", "offset_normal", "offset_tangent1", "offset_tangent2")
