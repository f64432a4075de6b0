"""The particle state on the device, kept in cell-sorted order between steps.

Layout choice (DualSPHysics style): every per-particle array lives on the device in the
order of the last sort by (cell hash, original index), with `original_id` mapping each
sorted position back to the scene's index. The alternative, the scene's order plus sorted
copies for the pair loops, would copy the sorted results back (a scatter) after every
stage; keeping one order means each stage reads and writes coalesced rows of the same
index space, and only `build_table` moves data (one gather per array, all in one launch).
Read-outs (`Particles`, derivatives, pairs) are put back in the scene's order on the host.

Shapes: N particles, d = dim; REAL is float32 or float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..particles import Particles

#: Bytes per particle the sort and the table add beyond the gathered arrays: the sort key
#: and its order (int64 each), the sort's own key/index double buffers (~4 x 8), the sorted
#: position of each original index (int32), and a summed density (REAL, summation).
SORT_BYTES_PER_PARTICLE = 8 + 8 + 32 + 4
#: Bytes per cell: cell_start and cell_end (int32).
BYTES_PER_CELL = 8


@dataclass(frozen=True)
class Field:
    """One per-particle device array: name, columns per particle (0: a 1-D array), dtype."""

    name: str
    columns: int
    dtype: type

    def row_bytes(self) -> int:
        return max(1, self.columns) * np.dtype(self.dtype).itemsize


def particle_fields(dim: int, real, has_frames: bool, has_bodies: bool,
                    integrator: str, shifting: bool) -> list[Field]:
    """The arrays that follow the particles through each sort (gathered in build_table).

    x_start, v_start, rho_start: the step's start (predictor-corrector); v_start and
    rho_start alone hold v^{n-1} and rho^{n-1} for 'verlet-dualsphysics'."""
    fields = [
        Field("x", dim, real), Field("v", dim, real), Field("rho", 0, real),
        Field("p", 0, real), Field("m", 0, real), Field("kind", 0, np.int8),
        Field("original_id", 0, np.int32), Field("cell_of", 0, np.int32),
        Field("drho", 0, real), Field("acc", dim, real), Field("visc_max", 0, real),
        Field("n_fluid_neighbours", 0, np.int32),
    ]
    if has_frames:
        fields += [Field("normal", dim, real), Field("tangent1", dim, real),
                   Field("spacing", 2, real), Field("curved", 0, np.int8)]
        if dim == 3:
            fields.append(Field("tangent2", dim, real))
    if has_bodies:
        fields += [Field("body_id", 0, np.int32), Field("contact_acc", dim, real)]
    if integrator == "predictor-corrector":
        fields += [Field("x_start", dim, real), Field("v_start", dim, real),
                   Field("rho_start", 0, real)]
    elif integrator == "verlet-dualsphysics":
        fields += [Field("v_start", dim, real), Field("rho_start", 0, real)]
    if shifting:
        fields.append(Field("shift", dim, real))
    return fields


def estimate_device_bytes(n: int, n_cells: int, fields: list[Field], real) -> int:
    """Device memory a scene needs [bytes]: each gathered array twice (it is gathered into
    a second buffer), the sort's work space and the cell table, plus 10% and 64 MiB for
    the compiled modules, CuPy's pool granularity and the body arrays."""
    per_particle = 2 * sum(f.row_bytes() for f in fields)
    per_particle += SORT_BYTES_PER_PARTICLE + np.dtype(real).itemsize
    needed = n * per_particle + n_cells * BYTES_PER_CELL
    return int(1.1 * needed) + 64 * 2**20


def check_device_memory(n: int, n_cells: int, fields: list[Field], real, device: str) -> int:
    """Raise MemoryError if the scene needs more device memory than is free; returns the
    estimate [bytes]."""
    import cupy

    needed = estimate_device_bytes(n, n_cells, fields, real)
    free = int(cupy.cuda.runtime.memGetInfo()[0])
    if needed > free:
        per_particle = 2 * sum(f.row_bytes() for f in fields) + SORT_BYTES_PER_PARTICLE
        raise MemoryError(
            f"the scene needs about {needed / 2**20:.1f} MiB of device memory ({needed} bytes "
            f"needed: {n} particles x ~{per_particle} bytes + {n_cells} cells x "
            f"{BYTES_PER_CELL} bytes, with margin) but only {free / 2**20:.1f} MiB "
            f"({free} bytes free) are free on {device}: use a larger dx (fewer particles), "
            "precision='float32', or a smaller domain (fewer cells)"
        )
    return needed


def host_column(particles: Particles, name: str, n: int, dim: int) -> np.ndarray | None:
    """The scene-order host array a field starts from (None: starts at zero)."""
    if name == "original_id":
        return np.arange(n, dtype=np.int32)
    if name == "cell_of":
        return np.full(n, -1, np.int32)
    if hasattr(particles, name):
        return getattr(particles, name)
    return None


class DeviceParticles:
    """Per-particle device arrays (attributes by field name), double-buffered for the sort.

    `reorder(order)` gathers every field into its second buffer in one launch
    (reorder_data) and swaps the buffers. Arrays that do not follow the sort (sort keys,
    the sorted position of each original index, the cell table) live beside them.
    """

    def __init__(self, particles: Particles, fields: list[Field], n_cells: int, real) -> None:
        import cupy

        n, dim = particles.n, particles.dim
        self.n, self.dim, self.n_cells, self.real = n, dim, n_cells, real
        self.fields = fields
        self.front: dict[str, cupy.ndarray] = {}
        self.back: dict[str, cupy.ndarray] = {}
        for f in fields:
            shape = (n, f.columns) if f.columns else (n,)
            start = host_column(particles, f.name, n, dim)
            if start is None:
                self.front[f.name] = cupy.zeros(shape, f.dtype)
            else:
                self.front[f.name] = cupy.asarray(
                    np.ascontiguousarray(np.asarray(start).reshape(shape), dtype=f.dtype))
            self.back[f.name] = cupy.empty(shape, f.dtype)
        self.sort_key = cupy.zeros(n, cupy.int64)
        self.sorted_index = cupy.arange(n, dtype=cupy.int32)
        self.rho_new = cupy.zeros(n, real)
        self.cell_start = cupy.full(max(1, n_cells), -1, cupy.int32)
        self.cell_end = cupy.zeros(max(1, n_cells), cupy.int32)
        self.placeholders: dict[np.dtype, cupy.ndarray] = {}
        row_words = [max(1, f.columns) for f in fields]
        word_bytes = [np.dtype(f.dtype).itemsize for f in fields]
        self.row_words = cupy.asarray(np.asarray(row_words, np.int32))
        self.word_bytes = cupy.asarray(np.asarray(word_bytes, np.int32))
        # pointer tables: [0] gathers front -> back, [1] back -> front (after a swap)
        fronts = cupy.asarray(np.asarray([self.front[f.name].data.ptr for f in fields], np.uint64))
        backs = cupy.asarray(np.asarray([self.back[f.name].data.ptr for f in fields], np.uint64))
        self.tables = ((fronts, backs), (backs, fronts))
        self.parity = 0

    def __getattr__(self, name: str):
        front = self.__dict__.get("front")
        if front is not None and name in front:
            return front[name]
        raise AttributeError(name)

    def has(self, name: str) -> bool:
        return name in self.front

    def optional(self, name: str, dtype=None):
        """The field, or a small placeholder of `dtype` (default REAL) for a kernel compiled
        without the term that reads it."""
        if name in self.front:
            return self.front[name]
        import cupy

        key = np.dtype(self.real if dtype is None else dtype)
        if key not in self.placeholders:
            self.placeholders[key] = cupy.zeros(3, key)
        return self.placeholders[key]

    def reorder(self, reorder_data, order) -> None:
        """Gather every field into sorted order: new[i] = old[order[i]] (one launch)."""
        sources, targets = self.tables[self.parity]
        blocks = min(4096, (self.n + 255) // 256)
        reorder_data((blocks, len(self.fields)), (256,),
                     (order, sources, targets, self.row_words, self.word_bytes, np.int32(self.n)))
        self.front, self.back = self.back, self.front
        self.parity ^= 1

    def to_scene_order(self, name: str) -> np.ndarray:
        """Host copy of a field in the scene's particle order (float fields as float64)."""
        order = self.front["original_id"].get()
        values = self.front[name].get()
        out = np.empty_like(values)
        out[order] = values
        if np.issubdtype(out.dtype, np.floating):
            out = out.astype(np.float64)
        return out
