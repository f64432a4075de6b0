"""The particle state on the device, kept in cell-sorted order between steps.

Layout choice (DualSPHysics style): every per-particle array lives on the device in the
order of the last sort by (cell hash, original index), with `original_id` mapping each
sorted position back to the scene's index. The alternative, the scene's order plus sorted
copies for the pair loops, would copy the sorted results back (a scatter) after every
stage; keeping one order means each stage reads and writes coalesced rows of the same
index space, and only `build_table` moves data (one gather per gathered array, all in one
launch).
Read-outs (`Particles`, derivatives, pairs) are put back in the scene's order on the host.

Three kinds of array (`Field.storage`):
- GATHERED: state that must follow its particle through the sort (positions, velocities,
  densities, ...), gathered in each build_table. Two ways (`gather_mode`): 'double' holds
  two buffers of each and gathers from one into the other in one launch; 'scratch' holds
  one buffer of each and one scratch buffer as wide as the widest row, and gathers a few
  arrays at a time into the scratch and copies them back (a launch and a copy per group,
  for 45 fewer bytes per particle in 3D float32). 'auto', the default, takes 'scratch'
  from SCRATCH_FROM particles up, where memory matters and a few more launches do not;
- RECOMPUTED: the rates an evaluation writes (acc, drho, ...), and the sorted cell_of,
  which build_table's find_cell_range writes for every row after the gather. Every integrator's
  evaluation is build_table then the kernels that write them, nothing reads them in
  between (twinsph/driver.py), and those kernels write every row, zero where a particle
  has no sum (walls, bodies, dropped particles): one buffer, never gathered. Between the
  evaluation and the next sort they are in the same sorted order as the gathered arrays,
  so read-outs and checkpoints go through `original_id` like the rest;
- FRAME: the surface frames of the Monaghan (2005) boundary force (normal, tangents,
  spacing, curved), which only walls and bodies have: one row per boundary particle, in
  the scene's order of the boundary particles, allocated once and never gathered. A
  kernel reaches the frame of the particle in sorted row k through the gathered
  `frame_id[k]` (-1 for fluid). Walls never change theirs; place_body_particles
  rewrites the bodies' rows as they turn.

Shapes: N particles, d = dim; REAL is float32 or float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..particles import BODY, WALL, Particles

#: Bytes per particle the sort and the table add beyond the particle arrays: the sort key
#: (int64, sorted in place), the sort's double buffer of it (int64, while it sorts) and the
#: sorted position of each original index (int32).
SORT_BYTES_PER_PARTICLE = 8 + 8 + 4
#: Bytes per cell: cell_start and cell_end (int32).
BYTES_PER_CELL = 8


GATHERED = "gathered"  # follows each sort: two buffers, gathered in build_table
RECOMPUTED = "recomputed"  # rewritten for every particle after each sort: one buffer
FRAME = "frame"  # one row per boundary particle, never gathered, through frame_id

#: How build_table gathers (module docstring); TWINSPH_GATHER picks one, 'auto' by default.
GATHER_MODES = ("auto", "double", "scratch")
#: 'auto' gathers through the scratch buffer from this many particles up.
SCRATCH_FROM = 2_000_000
#: The scratch buffer's regions start at multiples of this [bytes] (aligned rows).
SCRATCH_ALIGN = 256


def gather_mode(n: int) -> str:
    """'double' or 'scratch' for a scene of n particles (TWINSPH_GATHER, default 'auto')."""
    import os

    mode = os.environ.get("TWINSPH_GATHER", "auto")
    if mode not in GATHER_MODES:
        raise ValueError(f"TWINSPH_GATHER={mode!r} is not valid: expected one of {GATHER_MODES}")
    if mode == "auto":
        return "scratch" if n >= SCRATCH_FROM else "double"
    return mode


@dataclass(frozen=True)
class Field:
    """One device array of the particles: name, columns per row (0: a 1-D array), dtype,
    and how it is stored (GATHERED, RECOMPUTED or FRAME, see the module docstring)."""

    name: str
    columns: int
    dtype: type
    storage: str = GATHERED

    def row_bytes(self) -> int:
        return max(1, self.columns) * np.dtype(self.dtype).itemsize


def particle_fields(dim: int, real, has_frames: bool, has_bodies: bool,
                    integrator: str, shifting: bool, summation: bool = False) -> list[Field]:
    """The device arrays of a scene's particles.

    x_start, v_start, rho_start: the step's start (predictor-corrector); v_start and
    rho_start alone hold v^{n-1} and rho^{n-1} for 'verlet-dualsphysics'.

    RECOMPUTED: acc, visc_max, contact_acc (compute_force writes every row);
    drho, n_fluid_neighbours (compute_density_rate, or the one-pass compute_force, writes
    every row), shift and, under summation density, rho_new, the summed density
    (compute_density_rate writes every row); cell_of (find_cell_range writes every row,
    from the sorted positions, right after the gather). p stays GATHERED: the
    kernels read it of fluid particles only, which update_density_pressure rewrites after
    every sort, but state() returns it for every particle, and the p of walls, bodies and
    dropped particles is set once and never recomputed.

    FRAME (walls or bodies): normal, tangent1, tangent2 (3D), spacing, curved, reached
    through the gathered frame_id."""
    fields = [
        Field("x", dim, real), Field("v", dim, real), Field("rho", 0, real),
        Field("p", 0, real), Field("m", 0, real), Field("kind", 0, np.int8),
        Field("original_id", 0, np.int32), Field("cell_of", 0, np.int32, RECOMPUTED),
        Field("drho", 0, real, RECOMPUTED), Field("acc", dim, real, RECOMPUTED),
        Field("visc_max", 0, real, RECOMPUTED),
        Field("n_fluid_neighbours", 0, np.int32, RECOMPUTED),
    ]
    if has_frames:
        fields += [Field("frame_id", 0, np.int32),
                   Field("normal", dim, real, FRAME), Field("tangent1", dim, real, FRAME),
                   Field("spacing", 2, real, FRAME), Field("curved", 0, np.int8, FRAME)]
        if dim == 3:
            fields.append(Field("tangent2", dim, real, FRAME))
    if has_bodies:
        fields += [Field("body_id", 0, np.int32), Field("contact_acc", dim, real, RECOMPUTED)]
    if integrator == "predictor-corrector":
        fields += [Field("x_start", dim, real), Field("v_start", dim, real),
                   Field("rho_start", 0, real)]
    elif integrator == "verlet-dualsphysics":
        fields += [Field("v_start", dim, real), Field("rho_start", 0, real)]
    if shifting:
        fields.append(Field("shift", dim, real, RECOMPUTED))
    if summation:
        fields.append(Field("rho_new", 0, real, RECOMPUTED))
    return fields


def scratch_row_bytes(fields: list[Field]) -> int:
    """Row bytes of the 'scratch' gather's scratch buffer: the widest gathered row."""
    return max((f.row_bytes() for f in fields if f.storage == GATHERED), default=0)


def field_bytes_per_particle(fields: list[Field], gather: str = "double") -> int:
    """Device bytes per particle of the per-particle arrays among `fields`: each recomputed
    array once, each gathered array twice ('double': it is gathered into a second buffer)
    or once plus the scratch row ('scratch')."""
    gathered = sum(f.row_bytes() for f in fields if f.storage == GATHERED)
    recomputed = sum(f.row_bytes() for f in fields if f.storage == RECOMPUTED)
    if gather == "double":
        return 2 * gathered + recomputed
    return gathered + scratch_row_bytes(fields) + recomputed


def bytes_per_particle(fields: list[Field], gather: str = "double") -> int:
    """Device bytes per particle: its arrays and the sort's work space."""
    return field_bytes_per_particle(fields, gather) + SORT_BYTES_PER_PARTICLE


def bytes_per_boundary_particle(fields: list[Field]) -> int:
    """Device bytes per wall or body particle beyond `bytes_per_particle`: its frame row."""
    return sum(f.row_bytes() for f in fields if f.storage == FRAME)


def estimate_device_bytes(n: int, n_boundary: int, n_cells: int, fields: list[Field],
                          gather: str = "double") -> int:
    """Device memory a scene of n particles, n_boundary of them walls or bodies, needs
    [bytes]: `bytes_per_particle` for each particle, `bytes_per_boundary_particle` for each
    boundary particle and the cell table, plus 10% and 64 MiB for the compiled modules,
    CuPy's pool granularity and the body arrays."""
    needed = (n * bytes_per_particle(fields, gather)
              + n_boundary * bytes_per_boundary_particle(fields) + n_cells * BYTES_PER_CELL)
    return int(1.1 * needed) + 64 * 2**20


def check_device_memory(n: int, n_boundary: int, n_cells: int, fields: list[Field],
                        gather: str, device: str) -> int:
    """Raise MemoryError if the scene needs more device memory than is free; returns the
    estimate [bytes]."""
    import cupy

    needed = estimate_device_bytes(n, n_boundary, n_cells, fields, gather)
    free = int(cupy.cuda.runtime.memGetInfo()[0])
    if needed > free:
        per_particle = bytes_per_particle(fields, gather)
        per_boundary = bytes_per_boundary_particle(fields)
        raise MemoryError(
            f"the scene needs about {needed / 2**20:.1f} MiB of device memory ({needed} bytes "
            f"needed: {n} particles x ~{per_particle} bytes + {n_boundary} wall and body "
            f"particles x {per_boundary} bytes + {n_cells} cells x "
            f"{BYTES_PER_CELL} bytes, with margin) but only {free / 2**20:.1f} MiB "
            f"({free} bytes free) are free on {device}: use a larger dx (fewer particles), "
            "precision='float32', or a smaller domain (fewer cells)"
        )
    return needed


def boundary_rows(kind: np.ndarray) -> np.ndarray:
    """Scene indices of the wall and body particles, ascending: row j of the frame table
    is the frame of particle boundary_rows[j]. (Kinds never change but fluid -> LOST.)"""
    return np.flatnonzero((kind == WALL) | (kind == BODY))


def host_column(particles: Particles, name: str, n: int, dim: int) -> np.ndarray | None:
    """The scene-order host array a per-particle field starts from (None: starts at zero)."""
    if name == "original_id":
        return np.arange(n, dtype=np.int32)
    if name == "cell_of":
        return np.full(n, -1, np.int32)
    if name in ("x_start", "v_start", "rho_start"):  # as the reference: the initial state
        return getattr(particles, name.removesuffix("_start"))
    if name == "frame_id":
        ids = np.full(n, -1, np.int32)
        rows = boundary_rows(particles.kind)
        ids[rows] = np.arange(len(rows), dtype=np.int32)
        return ids
    if hasattr(particles, name):
        return getattr(particles, name)
    return None


@dataclass(frozen=True)
class ScratchGroup:
    """Gathered arrays that go through the scratch buffer together: their names, where
    each one's region starts in the scratch [bytes] and how long it is."""

    names: tuple[str, ...]
    offsets: tuple[int, ...]
    sizes: tuple[int, ...]


def scratch_groups(fields: list[Field], n: int) -> list[ScratchGroup]:
    """The gathered fields packed, widest first, into groups whose regions (aligned to
    SCRATCH_ALIGN) fit one scratch buffer of n rows of `scratch_row_bytes` (plus the
    alignment): each group is one gather launch."""
    gathered = sorted((f for f in fields if f.storage == GATHERED),
                      key=lambda f: -f.row_bytes())
    capacity = n * scratch_row_bytes(fields)
    groups: list[list[Field]] = []
    used: list[int] = []
    for f in gathered:
        size = n * f.row_bytes()
        for k, group in enumerate(groups):
            if used[k] + size <= capacity:
                group.append(f)
                used[k] += size
                break
        else:
            groups.append([f])
            used.append(size)
    out = []
    for group in groups:
        offsets, sizes, offset = [], [], 0
        for f in group:
            offsets.append(offset)
            sizes.append(n * f.row_bytes())
            offset += -(-(n * f.row_bytes()) // SCRATCH_ALIGN) * SCRATCH_ALIGN
        out.append(ScratchGroup(tuple(f.name for f in group), tuple(offsets), tuple(sizes)))
    return out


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
        for f in fields:
            if f.storage == FRAME:
                rows = np.asarray(getattr(particles, f.name))[self.boundary_rows]
                shape = (len(rows), f.columns) if f.columns else (len(rows),)
                self.frames[f.name] = cupy.asarray(
                    np.ascontiguousarray(rows.reshape(shape), dtype=f.dtype))
                continue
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
            size = max((g.offsets[-1] + g.sizes[-1] for g in self.groups), default=0)
            self.scratch = cupy.empty(max(1, size), cupy.uint8)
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
        keep their rows until their kernels rewrite them."""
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
