"""The particle state on the device, kept in cell-sorted order between steps.

Layout choice (DualSPHysics style): every per-particle array lives on the device in the
order of the last sort by (cell hash, original index), with `original_id` mapping each
sorted position back to the scene's index. The alternative, the scene's order plus sorted
copies for the pair loops, would copy the sorted results back (a scatter) after every
stage; keeping one order means each stage reads and writes coalesced rows of the same
index space, and only `build_table` moves data (the gather of the gathered arrays).
Read-outs (`Particles`, derivatives, pairs) are put back in the scene's order on the host.
Which arrays there are and how each is stored: gpu/layout.py.
"""

from __future__ import annotations

import numpy as np

from ..particles import Particles
from .layout import (
    FRAME,
    GATHERED,
    SCRATCH_HOST,
    Field,
    boundary_rows,
    first_boundary_id,
    host_column,
    scratch_groups,
)


class DeviceParticles:
    """The particles' device arrays (attributes by field name): the gathered ones in
    `front` (and, gathering 'double', their second buffers in `back`), the recomputed ones
    in one buffer each (`single`), the frame table of the wall and body particles
    (`frames`, rows in the scene's order of `boundary_rows`).

    `reorder()` gathers every gathered field into the order of the sorted keys: 'double' into the
    second buffers in one launch (reorder_data), then swaps the buffers; 'scratch' group by
    group into the scratch buffer, each array then copied back into its own buffer (the
    buffers never move). Arrays that do not follow the sort (sort keys, the sorted position
    of each original index, the cell table) live beside them.
    """

    def __init__(self, particles: Particles, fields: list[Field], n_cells: int, real,
                 gather: str = "double") -> None:
        import cupy

        if gather not in ("double", "scratch"):
            raise ValueError(f"gather={gather!r} is not valid: expected 'double' or 'scratch'")
        n, dim = particles.n, particles.dim
        self.n, self.dim, self.n_cells, self.real = n, dim, n_cells, real
        self.fields = fields
        self.gather = gather
        self.gathered = [f for f in fields if f.storage == GATHERED]
        self.front: dict[str, cupy.ndarray] = {}
        self.back: dict[str, cupy.ndarray] = {}
        self.single: dict[str, cupy.ndarray] = {}
        self.frames: dict[str, cupy.ndarray] = {}
        self.boundary_rows = boundary_rows(particles.kind)
        # where the layout holds no frame_id, a frame-table row is original_id less the
        # scene index of the first boundary particle (sph.cuh frame_row); else unused, -1
        by_id = not any(f.name == "frame_id" for f in fields)
        first = first_boundary_id(particles.kind) if by_id else None
        self.first_boundary = -1 if first is None else first
        for f in fields:
            if f.storage == FRAME:
                rows = np.asarray(getattr(particles, f.name))[self.boundary_rows]
                shape = (len(rows), f.columns) if f.columns else (len(rows),)
                self.frames[f.name] = cupy.asarray(
                    np.ascontiguousarray(rows.reshape(shape), dtype=f.dtype))
                continue
            if gather == "scratch" and f.name == SCRATCH_HOST:
                continue  # a view of the scratch, below
            shape = (n, f.columns) if f.columns else (n,)
            start = host_column(particles, f.name, n, dim)
            if start is None:
                values = cupy.zeros(shape, f.dtype)
            else:
                values = cupy.asarray(
                    np.ascontiguousarray(np.asarray(start).reshape(shape), dtype=f.dtype))
            if f.storage == GATHERED:
                self.front[f.name] = values
                if gather == "double":
                    self.back[f.name] = cupy.empty(shape, f.dtype)
            else:
                self.single[f.name] = values
        self.sort_key = cupy.zeros(n, cupy.int64)
        self.sorted_index = cupy.arange(n, dtype=cupy.int32)
        self.cell_start = cupy.full(max(1, n_cells), -1, cupy.int32)
        self.cell_end = cupy.zeros(max(1, n_cells), cupy.int32)
        self.placeholders: dict[np.dtype, cupy.ndarray] = {}
        self.parity = 0
        if gather == "double":
            # pointer tables: [0] gathers front -> back, [1] back -> front (after a swap)
            self.launches = [self._launch_tables(self.gathered, self.front, self.back)]
            fronts, backs = self.launches[0][:2]
            self.tables = ((fronts, backs), (backs, fronts))
        else:
            self.groups = scratch_groups(fields, n)
            host = next(f for f in fields if f.name == SCRATCH_HOST)
            host_bytes = n * host.row_bytes()
            size = max([host_bytes] + [g.offsets[-1] + g.sizes[-1] for g in self.groups])
            # acc's rows are the scratch's first bytes: dead while build_table gathers
            # (gpu/layout.py SCRATCH_HOST), rewritten by the force kernel after it
            self.scratch = cupy.empty(max(1, size), cupy.uint8)
            self.single[SCRATCH_HOST] = (self.scratch[:host_bytes].view(host.dtype)
                                         .reshape(n, host.columns))
            self.single[SCRATCH_HOST][...] = 0
            by_name = {f.name: f for f in self.gathered}
            self.launches = []
            for g in self.groups:
                group_fields = [by_name[name] for name in g.names]
                targets = {name: self.scratch.data.ptr + offset
                           for name, offset in zip(g.names, g.offsets, strict=True)}
                self.launches.append(self._launch_tables(group_fields, self.front, targets))

    @staticmethod
    def _launch_tables(fields: list[Field], sources: dict, targets: dict):
        """Device tables of one reorder_data launch: source and target addresses, words per
        row and bytes per word of each array."""
        import cupy

        def address(buffer):
            return buffer if isinstance(buffer, int) else buffer.data.ptr

        return (cupy.asarray(np.asarray([address(sources[f.name]) for f in fields], np.uint64)),
                cupy.asarray(np.asarray([address(targets[f.name]) for f in fields], np.uint64)),
                cupy.asarray(np.asarray([max(1, f.columns) for f in fields], np.int32)),
                cupy.asarray(np.asarray([np.dtype(f.dtype).itemsize for f in fields],
                                        np.int32)))

    def __getattr__(self, name: str):
        for buffers in ("front", "single", "frames"):
            arrays = self.__dict__.get(buffers)
            if arrays is not None and name in arrays:
                return arrays[name]
        raise AttributeError(name)

    def has(self, name: str) -> bool:
        return name in self.front or name in self.single or name in self.frames

    def array(self, name: str):
        """The field's current buffer: sorted order for the per-particle fields (between
        stages), frame-table rows for the frames."""
        for arrays in (self.front, self.single, self.frames):
            if name in arrays:
                return arrays[name]
        raise KeyError(name)

    def optional(self, name: str, dtype=None):
        """The field, or a small placeholder of `dtype` (default REAL) for a kernel compiled
        without the term that reads it."""
        if self.has(name):
            return self.array(name)
        import cupy

        key = np.dtype(self.real if dtype is None else dtype)
        if key not in self.placeholders:
            self.placeholders[key] = cupy.zeros(3, key)
        return self.placeholders[key]

    def reorder(self, reorder_data) -> None:
        """Gather every gathered field into the order of the sorted keys: new[i] =
        old[sorted_index[sort_key[i] mod n]] (table.cu reorder_data). The recomputed fields
        keep their rows until their kernels rewrite them, but for acc under 'scratch', whose
        buffer the gather uses."""
        blocks = min(4096, (self.n + 255) // 256)
        order = (self.sort_key, self.sorted_index)
        if self.gather == "double":
            sources, targets = self.tables[self.parity]
            _, _, row_words, word_bytes = self.launches[0]
            reorder_data((blocks, len(self.gathered)), (256,),
                         (*order, sources, targets, row_words, word_bytes, np.int32(self.n)))
            self.front, self.back = self.back, self.front
            self.parity ^= 1
            return
        for group, tables in zip(self.groups, self.launches, strict=True):
            sources, targets, row_words, word_bytes = tables
            reorder_data((blocks, len(group.names)), (256,),
                         (*order, sources, targets, row_words, word_bytes, np.int32(self.n)))
            for name, offset, size in zip(group.names, group.offsets, group.sizes,
                                          strict=True):
                if size:
                    self.front[name].data.copy_from_device_async(self.scratch.data + offset,
                                                                 size)

    def to_scene_order(self, name: str) -> np.ndarray:
        """Host copy of a field in the scene's particle order, one row per particle (float
        fields as float64). A frame field's fluid rows are zero: fluid particles have no
        frame (twinsph.particles)."""
        if name in self.frames:
            table = self.frames[name].get()
            out = np.zeros((self.n, *table.shape[1:]), table.dtype)
            out[self.boundary_rows] = table
        else:
            order = self.front["original_id"].get()
            values = self.array(name).get()
            out = np.empty_like(values)
            out[order] = values
        if np.issubdtype(out.dtype, np.floating):
            out = out.astype(np.float64)
        return out
