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
in the pair stages (fluid and body particles; walls do no work as the particle a).
The other stages (building the linked lists, advect, move_body, the time step and the
watch) are O(N) and light; they run serially, as in the reference.

Threads: `threads=` here, else Numba's current count (`numba.set_num_threads`, or the
environment variable NUMBA_NUM_THREADS; by default every core).
"""

from __future__ import annotations

import types

import numba
import numpy as np
from numba import njit

from ..particles import BODY, FLUID
from . import density, force
from .backend import ReferenceBackend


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


def balanced_blocks(kind: np.ndarray, n_blocks: int) -> np.ndarray:
    """(n_blocks + 1,) bounds of contiguous index blocks holding equal numbers of fluid and
    body particles (the ones the pair stages do work for)."""
    busy = np.cumsum((kind == FLUID) | (kind == BODY))
    total = int(busy[-1]) if busy.size else 0
    targets = (np.arange(1, n_blocks) * total) // n_blocks
    inner = np.searchsorted(busy, targets, side="right")
    return np.concatenate(([0], inner, [kind.shape[0]])).astype(np.int64)


class ParallelBackend(ReferenceBackend):
    """ReferenceBackend with the two pair stages on several threads; identical results."""

    name = "parallel"

    def __init__(self, particles, bodies, params, plan, domain, precision=None,
                 threads: int | None = None) -> None:
        super().__init__(particles, bodies, params, plan, domain, precision)
        available = numba.config.NUMBA_NUM_THREADS
        if threads is None:
            threads = numba.get_num_threads()
        if not (isinstance(threads, int) and 1 <= threads <= available):
            raise ValueError(f"threads={threads!r} is not valid: expected an integer from 1 "
                             f"to {available} (NUMBA_NUM_THREADS)")
        self.threads = threads
        self.device = f"CPU, {threads} threads (Numba parallel)"
        self.blocks = balanced_blocks(self.particles.kind, threads)

    def build_table(self) -> None:
        lost_before = self.lost
        super().build_table()
        if self.lost != lost_before:  # dropped particles no longer take work
            self.blocks = balanced_blocks(self.particles.kind, self.threads)

    def _threads(self):
        numba.set_num_threads(self.threads)

    def compute_density_pressure(self, density_step: float = 0.0) -> None:
        self._threads()
        pt = self.particles
        compute_density_pressure(pt.x, pt.v, pt.rho, pt.m, pt.kind, self.grid, self.head,
                                 self.next_in_cell, self.cell_of, self.phys, density_step,
                                 self.drho, pt.p, self.n_fluid_neighbours, self.shift,
                                 self.blocks)

    def compute_force(self) -> None:
        self._threads()
        pt = self.particles
        compute_force(pt.x, pt.v, pt.rho, pt.p, pt.m, pt.kind, pt.body_id, pt.normal,
                      pt.tangent1, pt.tangent2, pt.spacing, pt.curved, self.grid, self.head,
                      self.next_in_cell, self.cell_of, self.phys, self.acc,
                      self.contact_acc, self.visc_max, self.blocks)
