"""The layout of the particle state on the device: which arrays a scene's particles have, how
each is stored, and how many bytes that takes (the estimate checked before allocating).

Three kinds of array (`Field.storage`):
- GATHERED: state that must follow its particle through the sort (positions, velocities,
  densities, ...), gathered in each build_table. Two ways (`gather_mode`): 'double' holds
  two buffers of each and gathers from one into the other in one launch; 'scratch' holds
  one buffer of each and one scratch buffer as wide as the widest row, and gathers a few
  arrays at a time into the scratch and copies them back (a launch and a copy per group,
  `scratch_groups`). The scratch is the buffer of acc (SCRATCH_HOST), whose rows are dead
  while the gather runs: 37 fewer bytes per particle than 'double' in 3D float32. 'auto',
  the default, takes 'scratch' from SCRATCH_FROM particles up, where memory matters and a
  few more launches do not;
- RECOMPUTED: the rates an evaluation writes (acc, drho, ...). Every integrator's
  evaluation is build_table then the kernels that write them, nothing reads them in
  between (twinsph/driver.py), and those kernels write every row, zero where a
  particle has no sum (walls, bodies, dropped particles): one buffer, never gathered.
  Between the evaluation and the next sort they are in the same sorted order as the
  gathered arrays, so read-outs and checkpoints go through `original_id` like the rest;
- FRAME: the surface frames of the Monaghan (2005) boundary force (normal, tangents,
  spacing, curved), which only walls and bodies have: one row per boundary particle, in
  the scene's order of the boundary particles, allocated once and never gathered. A
  kernel reaches the frame of the particle in sorted row k at original_id[k] less the
  scene index of the first boundary particle, where those are one run of indices (the
  scenes twinsph.geometry builds), else through the gathered `frame_id[k]` (-1 for
  fluid). Walls never change theirs; place_body_particles rewrites the bodies' rows as
  they turn.

Needs no CuPy but in `check_device_memory` (tests/test_device_layout.py runs it on a CPU).
Shapes: N particles, d = dim; REAL is float32 or float64.
"""


from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..particles import BODY, FLUID, LOST, WALL, Particles

#: Bytes per particle the sort and the table add beyond the particle arrays: the sort key
#: (int64, sorted in place), the sort's double buffer of it (int64, while it sorts) and the
#: sorted position of each original index (int32).
SORT_BYTES_PER_PARTICLE = 8 + 8 + 4
#: Bytes per cell: cell_start and cell_end (int32).
BYTES_PER_CELL = 8


GATHERED = "gathered"  # follows each sort: gathered in build_table (see gather_mode)
RECOMPUTED = "recomputed"  # rewritten for every particle after each sort: one buffer
FRAME = "frame"  # one row per boundary particle, never gathered, through frame_id

#: How build_table gathers (module docstring): 'auto' picks by size; the tests set GATHER to
#: each mode to hold their results equal.
GATHER_MODES = ("auto", "double", "scratch")
GATHER = "auto"
#: 'auto' gathers through the scratch buffer from this many particles up.
SCRATCH_FROM = 2_000_000
#: The scratch buffer's regions start at multiples of this [bytes] (aligned rows).
SCRATCH_ALIGN = 256


def gather_mode(n: int) -> str:
    """'double' or 'scratch' for a scene of n particles (GATHER, 'auto': by size)."""
    mode = GATHER
    if mode not in GATHER_MODES:
        raise ValueError(f"GATHER={mode!r} is not valid: expected one of {GATHER_MODES}")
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


def kind_masses(particles: Particles) -> tuple[float, float, float] | None:
    """The one particle mass of the fluid, the walls and the bodies (0 for a kind the scene
    has none of), or None if the particles of some kind differ in mass (bodies of two
    densities, say). A dropped (LOST) particle was fluid."""
    kind = np.where(particles.kind == LOST, FLUID, particles.kind)
    masses = []
    for k in (FLUID, WALL, BODY):
        values = np.unique(particles.m[kind == k])
        if len(values) > 1:
            return None
        masses.append(float(values[0]) if len(values) else 0.0)
    return tuple(masses)


def first_boundary_id(kind: np.ndarray) -> int | None:
    """The scene index of the first wall or body particle where the boundary particles are
    one run of scene indices (the frame table's row of one is then its index less this, and
    no frame_id array is needed: sph.cuh frame_row), else None (or no boundary particle)."""
    rows = boundary_rows(kind)
    if len(rows) == 0 or rows[-1] - rows[0] + 1 != len(rows):
        return None
    return int(rows[0])


def particle_fields(dim: int, real, has_frames: bool, has_bodies: bool,
                    integrator: str, shifting: bool, summation: bool = False,
                    uniform_mass: bool = False, frames_by_id: bool = False,
                    table_skin: bool = False, no_slip: bool = False) -> list[Field]:
    """The device arrays of a scene's particles.

    m, the masses, only where some kind's particles differ in mass (not `uniform_mass`,
    `kind_masses` None): else the kernels take each kind's one mass from the Physics
    constants (sph.cuh particle_mass). No kernel writes m, so read-outs take it from the
    host's copy of the scene. frame_id, the frame-table row of each particle, only where
    the boundary particles are not one run of scene indices (not `frames_by_id`,
    `first_boundary_id` None).

    x_start, v_start, rho_start: the step's start (predictor-corrector); v_start and
    rho_start alone hold v^{n-1} and rho^{n-1} for 'verlet-dualsphysics'.

    RECOMPUTED: acc, visc_max, contact_acc (compute_force writes every row);
    drho, n_fluid_neighbours (compute_density_rate, or the one-pass compute_force, writes
    every row), shift and, under summation density, rho_new, the summed density
    (compute_density_rate writes every row). No cell_of: each kernel recomputes a
    particle's cell from its position (sph.cuh cell_of). p stays GATHERED: the
    kernels read it of fluid particles only, which update_density_pressure rewrites after
    every sort, but state() returns it for every particle, and the p of walls, bodies and
    dropped particles is set once and never recomputed.

    x_built, with a table skin (twinsph/grid.py): the positions the table was built from,
    copied from x after each sort, so RECOMPUTED too (one buffer, in the sorted order).

    v_visc, with wall_slip 'no-slip': the velocity the viscous terms see of each wall and
    body particle (Adami et al. 2012, eq. 23). RECOMPUTED, not gathered: it is a function
    of the fluid's velocities around each particle, which the wall_pressure kernel, run in
    every evaluation after the sort and before compute_force, sums again for every row
    (zero for the fluid's, which nothing reads).

    FRAME (walls or bodies): normal, tangent1, tangent2 (3D), spacing, curved, reached
    through the gathered frame_id."""
    fields = [
        Field("x", dim, real), Field("v", dim, real), Field("rho", 0, real),
        Field("p", 0, real), Field("kind", 0, np.int8),
        Field("original_id", 0, np.int32), Field("drho", 0, real, RECOMPUTED),
        Field("acc", dim, real, RECOMPUTED), Field("visc_max", 0, real, RECOMPUTED),
        # int16: at most ~900 inside the support in 3D at h/dx = 3, the largest allowed
        Field("n_fluid_neighbours", 0, np.int16, RECOMPUTED),
    ]
    if not uniform_mass:
        fields.append(Field("m", 0, real))
    if has_frames:
        if not frames_by_id:
            fields.append(Field("frame_id", 0, np.int32))
        fields += [Field("normal", dim, real, FRAME), Field("tangent1", dim, real, FRAME),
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
    if table_skin:
        fields.append(Field("x_built", dim, real, RECOMPUTED))
    if no_slip:
        fields.append(Field("v_visc", dim, real, RECOMPUTED))
    return fields


#: The recomputed field whose buffer is also the 'scratch' gather's scratch. Its rows are
#: dead while build_table gathers: the force kernel rewrites every one after the sort, and
#: nothing reads them before it (the RECOMPUTED rule above). A row of acc is d REAL, as wide
#: as the widest gathered row (x, v), so the scratch costs no memory of its own.
SCRATCH_HOST = "acc"


def scratch_row_bytes(fields: list[Field]) -> int:
    """Row bytes of the 'scratch' gather's scratch buffer: the widest gathered row."""
    return max((f.row_bytes() for f in fields if f.storage == GATHERED), default=0)


def scratch_host_row_bytes(fields: list[Field]) -> int:
    """Row bytes of SCRATCH_HOST, the recomputed field the scratch shares its buffer with."""
    return next(f.row_bytes() for f in fields if f.name == SCRATCH_HOST)


def field_bytes_per_particle(fields: list[Field], gather: str = "double") -> int:
    """Device bytes per particle of the per-particle arrays among `fields`: each recomputed
    array once, each gathered array twice ('double': it is gathered into a second buffer)
    or once ('scratch': the scratch is SCRATCH_HOST's buffer, widened if a gathered row is
    wider)."""
    gathered = sum(f.row_bytes() for f in fields if f.storage == GATHERED)
    recomputed = sum(f.row_bytes() for f in fields if f.storage == RECOMPUTED)
    if gather == "double":
        return 2 * gathered + recomputed
    return (gathered + recomputed
            + max(0, scratch_row_bytes(fields) - scratch_host_row_bytes(fields)))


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


