"""build_table on the device: hash, sort, reorder, cell ranges, watch (kernels in table.cu).

The poster's GPU method (Green 2008, CUDA Samples `particles`): each particle's cell hash
hash = (c_x n_y + c_y) n_z + c_z (the grid of reference.table.make_grid), a device sort of
the key (cell order) * N + original index (so that within a cell particles stand in
ascending original index, the order of the reference's linked lists, and every pair sum adds
its terms in the reference's order), a gather of the state into that order (the keys alone
are sorted: each one names its particle, and sorted_index says where that particle is
stored), and each cell's [start, end) in the sorted arrays. The cell of a sorted row is not
stored: each kernel recomputes it from the position (sph.cuh cell_of). The cells are sorted
in row-major order (a Z-order of the cells was 2-5% slower in 3D: docs/decisions.md,
*The Z-order cell order*).
"""

from __future__ import annotations

import math

import numpy as np

THREADS = 256
DISPLACEMENT_THREADS = 256  # table.cu DISPLACEMENT_THREADS
MAX_DISPLACEMENT_BLOCKS = 1024


def blocks_for(n: int, threads: int = THREADS) -> int:
    return max(1, (n + threads - 1) // threads)


def build_table(kernels, state, grid_buffer, phys_buffer, lost_count, fault, drop: bool) -> None:
    """Hash, sort and reorder the particles, then find each cell's range and watch for
    faults; with a table skin, keep the positions the table is built from (x_built). No
    host synchronisation: the sort is CuPy's (Thrust, par_nosync)."""
    n = state.n
    blocks = (blocks_for(n),)
    kernels.calc_hash(blocks, (THREADS,), (
        state.x, state.v, state.kind, state.original_id, state.sort_key,
        lost_count, grid_buffer, np.int32(drop), np.int32(n)))
    state.sort_key.sort()  # in place; reorder_data reads each row's origin from the keys
    state.reorder(kernels.reorder_data)
    state.cell_start.data.memset_async(0xFF, state.cell_start.nbytes)  # -1: empty cell
    kernels.find_cell_range(blocks, (THREADS,), (
        state.x, state.kind, state.original_id, grid_buffer, state.cell_start, state.cell_end,
        state.sorted_index, np.int32(n)))
    if state.has("x_built"):
        state.x_built.data.copy_from_device_async(state.x.data, state.x.nbytes)
    watch(kernels, state, phys_buffer, grid_buffer, fault)


def watch(kernels, state, phys_buffer, grid_buffer, fault) -> None:
    """The step's watch for faults (every step, kept table or not)."""
    n = state.n
    kernels.watch((blocks_for(n),), (THREADS,), (
        state.x, state.v, state.rho, state.kind, state.original_id, phys_buffer, grid_buffer,
        fault, np.int32(n)))


def measure_displacement(kernels, state, grid_buffer, largest2, host_word) -> None:
    """Queue the measure of the farthest move since the table was built (table.cu
    largest_displacement, reference/table.py) and its copy into `host_word`, 8 bytes of
    pinned host memory: read it (`displacement_in`) once the device has got that far."""
    n = state.n
    largest2.data.memset_async(0, largest2.nbytes)
    blocks = min(MAX_DISPLACEMENT_BLOCKS, blocks_for(n, DISPLACEMENT_THREADS))
    kernels.largest_displacement((blocks,), (DISPLACEMENT_THREADS,), (
        state.x, state.x_built, state.kind, grid_buffer, largest2, np.int32(n)))
    largest2.data.copy_to_host_async(host_word.ptr, largest2.nbytes)


def displacement_in(host_word) -> float:
    """The farthest move [m] (inf: a particle has left the grid) that `measure_displacement`
    copied into `host_word`."""
    return math.sqrt(float(np.frombuffer(host_word, np.float64, 1)[0]))


def neighbour_pairs(kernels, state, grid_buffer, phys_buffer) -> np.ndarray:
    """(P, 2) ordered pairs (a, b), a != b, r_ab < 2h, in original indices (tests)."""
    import cupy

    n = state.n
    counts = cupy.zeros(n, cupy.int64)
    kernels.count_pairs((blocks_for(n),), (THREADS,), (
        state.x, state.kind, state.cell_start, state.cell_end, state.original_id,
        phys_buffer, grid_buffer, counts, np.int32(n)))
    first = cupy.cumsum(counts) - counts
    total = int(counts.sum())
    pairs = cupy.zeros((max(total, 1), 2), cupy.int64)
    kernels.list_pairs((blocks_for(n),), (THREADS,), (
        state.x, state.kind, state.cell_start, state.cell_end, state.original_id,
        phys_buffer, grid_buffer, first, pairs, np.int32(n)))
    return pairs[:total].get()
