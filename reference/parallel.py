"""The multi-core CPU backend: the reference's own pair stages, compiled with Numba's
parallel=True, for users without an NVIDIA card.

There is no second copy of the physics. `compute_density_pressure` and `compute_force`
(reference/density.py, force.py) loop over blocks of particles with `prange`; compiled
serially, as the reference does, prange is range and one block holds every particle.
Here the same Python functions are compiled a second time with parallel=True, and prange
hands one block to each thread. Every particle sums over its own neighbours and writes only
its own entries (a gather, never a scatter), so no two threads write the same place and
each sum runs in the serial order: the results equal the reference's to the bit, whatever
the number of threads. The per-body force and torque sums stay in `move_body`, serial, in
particle order.

The blocks are contiguous index ranges holding equal numbers of particles that take part
in the pair stages (fluid and body particles; walls do no work as the particle a). Every
few steps the particles are re-stored in cell order (ParallelBackend.reorder), so that a
thread's neighbours stay near each other in memory however the flow mixes them; the
linked lists keep the original index order, so the sums, and the results, do not change.
`advect` is compiled the same way (each particle moves itself; the fault's lowest index
is a min-reduction), and so are the one-pass integrator's Tait pressure loop and the cell
hashes of the table build (its linking stays serial: each list is a chain). The other
stages (move_body, the time step and the watch) are O(N) and light; they run serially, as
in the reference.

Threads: `threads=` here, else Numba's current count (`numba.set_num_threads`, or the
environment variable NUMBA_NUM_THREADS; by default every core).
"""

from __future__ import annotations

import types
from dataclasses import fields

import numba
import numpy as np
from numba import njit

from ..particles import BODY, FLUID, Bodies, Particles
from . import advect as advect_module
from . import density, force, table
from .backend import ReferenceBackend
from .periodic import wrap_into_box
from .watch import drop_outside


def parallel_twin(dispatcher):
    """The Python function behind a serial `njit` stage, compiled again with parallel=True.

    The twin is a copy of the function under its own qualified name, because Numba's disk
    cache is keyed by the function's name and not by the compile flags: without it the
    serial and the parallel compilations would overwrite each other in the cache.
    """
    function = dispatcher.py_func
    twin = types.FunctionType(function.__code__, function.__globals__,
                              function.__name__ + "_parallel", function.__defaults__,
                              function.__closure__)
    twin.__qualname__ = function.__qualname__ + "_parallel"
    twin.__doc__ = function.__doc__
    return njit(cache=True, parallel=True)(twin)


compute_density_pressure = parallel_twin(density.compute_density_pressure)
compute_force = parallel_twin(force.compute_force)
advect = parallel_twin(advect_module.advect)
tait_pressures = parallel_twin(density.tait_pressures)
build_table_in_rank_order = parallel_twin(table.build_table_in_rank_order)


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
    and slow down several times (benchmarks/NOTES.md). The lists are linked in ascending
    original index (`build_table_in_rank_order`), so every sum keeps the reference's order.
    Body particles keep their slots, so `move_body` sums them in the reference's order.
    `self.rank[slot]` is the original index of the particle in a slot; everything the driver
    reads (state, derivatives, neighbour counts and pairs, faults) is in original order.
    """

    name = "parallel"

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
        self.device = f"CPU, {threads} threads (Numba parallel)"
        self.blocks = balanced_blocks(self.particles.kind, threads)
        self.slot_of = np.arange(self.particles.n, dtype=np.int64)  # inverse of rank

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
            # np.take: 5x faster than array[source] on 25 arrays (benchmarks/NOTES.md)
            array[...] = np.take(array, source, axis=0)
        self.rank = self.rank[source]
        self.slot_of[self.rank] = np.arange(kind.shape[0])
        self.blocks = balanced_blocks(kind, self.threads)

    def in_original_order(self, array: np.ndarray) -> np.ndarray:
        """A copy of a per-slot array with its rows in original particle order."""
        return array[self.slot_of]

    # ------------------------------------------------------------------ stages
    def rebuild_table(self) -> None:
        builds = self.table_builds
        if self.reorder_interval and builds and builds % self.reorder_interval == 0:
            self.reorder()
        pt = self.particles
        if self.grid.periodic.any():
            wrap_into_box(pt.x, self.grid.periodic, self.grid.lo, self.grid.box_length)
        outside = build_table_in_rank_order(pt.x, pt.kind, self.grid, self.head,
                                            self.next_in_cell, self.cell_of, self.slot_of)
        if outside and self.params.on_leave == "drop":
            dropped = drop_outside(pt.x, pt.v, pt.kind, self.cell_of)
            if dropped:  # dropped particles no longer take work
                self.lost += dropped
                self.blocks = balanced_blocks(pt.kind, self.threads)

    # the same stage functions as the reference's, compiled with parallel=True
    density_stage = staticmethod(compute_density_pressure)
    force_stage = staticmethod(compute_force)
    advect_stage = staticmethod(advect)
    pressure_stage = staticmethod(tait_pressures)

    def compute_density_pressure(self, density_step: float = 0.0) -> None:
        numba.set_num_threads(self.threads)
        super().compute_density_pressure(density_step)

    def compute_force(self) -> None:
        numba.set_num_threads(self.threads)
        super().compute_force()

    def compute_rates(self) -> None:
        numba.set_num_threads(self.threads)
        super().compute_rates()

    def advect(self, phase: str, dt: float, t: float = 0.0) -> None:
        numba.set_num_threads(self.threads)
        super().advect(phase, dt, t)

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
