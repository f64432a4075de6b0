"""From shapes to particles: fluid lattices, tank walls, rigid-body surfaces.

Spacing choices (SI units):
- fluid: a Cartesian lattice of spacing dx, particles at lo + (i + 1/2) dx, mass rho0 dx^d;
- walls: a tank's wall particles sit one spacing dx outside its given faces (floor at
  lo[1] - dx, side walls at lo - dx and hi + dx; the tank is open on the face opposite to
  gravity, +y by default, `Scene.up`): the repulsive force holds the first fluid
  layer off a wall at about 1.3-1.4 dx (measured in a still tank), so fluid that fills the
  tank up to its faces starts close to that balance instead of being thrown off the walls
  (starting it flush at dx/2 gave a dam-break front 30% ahead of the experiment, 12% with
  the gap). Each face is its own lattice spanning the whole face, edges included,
  with spacing L / ceil(L / dx) <= dx along each face direction; faces meeting at an edge
  both keep their edge row, each with its own normal, so the tangential weights of one face
  sum to one right up to the edge. A wall particle carries the mass of a fluid particle,
  rho0 dx^d (it enters only through the factor m_k / (m_a + m_k) of Monaghan 2005);
- walls with boundary='dbc' (dynamic boundary particles, Crespo et al. 2007): the fluid's
  own lattice continued ceil(2h/dx) spacings beyond the floor and the side walls (a full
  kernel support), up to the tank's top, mass rho0 dx^d, starting at the density of the
  still water above them (none above: rho0), so that a tank at rest starts in balance;
- bodies: they displace fluid boxes (no fluid particle inside a body or within dx of its
  surface); surface particles at spacing <= dx (circle: 2 pi r / ceil(2 pi r / dx); sphere: a
  Fibonacci lattice of ceil(4 pi r^2 / dx^2) points; rectangle and box: a lattice per face as
  for walls). Each carries M / n_k of the body's mass M; M and the moments of inertia come
  from the solid shape (docs/theory.md section 12), not from the particles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .particles import BODY, FLUID, WALL, Bodies, Particles
from .scene import Parameters, Scene, body_volume, up_direction


@dataclass
class Surface:
    """Boundary particles of one shape with their surface frame."""

    x: np.ndarray
    normal: np.ndarray
    tangent1: np.ndarray
    tangent2: np.ndarray
    spacing: np.ndarray
    curved: np.ndarray


def lattice_points(lo, hi, dx: float) -> np.ndarray:
    """Cell-centred lattice of spacing dx in the box [lo, hi]: (n, d)."""
    axes = [a + (np.arange(count) + 0.5) * dx
            for a, count in zip(lo, lattice_counts(lo, hi, dx), strict=True)]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def _face(origin, edges: list[np.ndarray], normal, dx: float) -> Surface:
    """A flat lattice spanning origin + s e1 (+ t e2), edges included, spacing <= dx."""
    dim = len(origin)
    counts = [max(1, math.ceil(np.linalg.norm(e) / dx - 1e-9)) for e in edges]
    params = np.meshgrid(*[np.arange(c + 1) / c for c in counts], indexing="ij")
    x = np.array(origin, dtype=float) + sum(
        p.ravel()[:, None] * e[None, :] for p, e in zip(params, edges, strict=True)
    )
    n = len(x)
    tangents = [e / np.linalg.norm(e) for e in edges]
    spacing = np.zeros((n, 2))
    for i, (e, c) in enumerate(zip(edges, counts, strict=True)):
        spacing[:, i] = np.linalg.norm(e) / c
    t2 = tangents[1] if len(tangents) > 1 else np.zeros(dim)
    return Surface(
        x=x,
        normal=np.tile(np.asarray(normal, float), (n, 1)),
        tangent1=np.tile(tangents[0], (n, 1)),
        tangent2=np.tile(t2, (n, 1)),
        spacing=spacing,
        curved=np.zeros(n, np.int8),
    )


def _join(surfaces: list[Surface]) -> Surface:
    fields = Surface.__annotations__
    return Surface(*[np.concatenate([getattr(s, f) for s in surfaces]) for f in fields])


def _unit(axis: int, dim: int, sign: float = 1.0) -> np.ndarray:
    e = np.zeros(dim)
    e[axis] = sign
    return e


def box_faces(lo, hi, dx: float, inward: bool, open_top: bool,
              up: tuple[int, int] = (1, 1)) -> Surface:
    """Faces of the box [lo, hi]: normals inward (tank) or outward (body). With `open_top`,
    the face on the `up` = (axis, sign) side is left out (+y by default)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim = len(lo)
    size = hi - lo
    faces = []
    for axis in range(dim):
        others = [a for a in range(dim) if a != axis]
        edges = [_unit(a, dim) * size[a] for a in others]
        for side, plane in ((-1.0, lo[axis]), (1.0, hi[axis])):
            if open_top and (axis, side) == (up[0], float(up[1])):
                continue
            origin = lo.copy()
            origin[axis] = plane
            sign = -side if inward else side
            faces.append(_face(origin, edges, _unit(axis, dim, sign), dx))
    return _join(faces)


def circle_surface(radius: float, dx: float) -> Surface:
    """Circle of particles about the origin with outward normals (curved)."""
    count = max(8, math.ceil(2 * math.pi * radius / dx - 1e-9))
    theta = 2 * math.pi * np.arange(count) / count
    normal = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return Surface(
        x=radius * normal,
        normal=normal,
        tangent1=np.stack([-np.sin(theta), np.cos(theta)], axis=1),
        tangent2=np.zeros((count, 2)),
        spacing=np.tile([2 * math.pi * radius / count, 0.0], (count, 1)),
        curved=np.ones(count, np.int8),
    )


def sphere_surface(radius: float, dx: float) -> Surface:
    """Fibonacci lattice on a sphere about the origin, outward normals (curved)."""
    count = max(20, math.ceil(4 * math.pi * radius**2 / dx**2 - 1e-9))
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = math.pi * (1 + 5**0.5) * k
    normal = np.stack(
        [np.cos(azimuth) * np.sin(polar), np.cos(polar), np.sin(azimuth) * np.sin(polar)], axis=1
    )
    # Any orthonormal tangents: a curved surface uses only the normal and the spacing.
    helper = np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 0, 1.0]])
    t1 = np.cross(normal, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    spacing = math.sqrt(4 * math.pi * radius**2 / count)
    return Surface(
        x=radius * normal,
        normal=normal,
        tangent1=t1,
        tangent2=np.cross(normal, t1),
        spacing=np.tile([spacing, spacing], (count, 1)),
        curved=np.ones(count, np.int8),
    )


def body_surface(shape: str, size: tuple[float, ...], dx: float) -> Surface:
    if shape == "circle":
        return circle_surface(size[0], dx)
    if shape == "sphere":
        return sphere_surface(size[0], dx)
    half = 0.5 * np.asarray(size)
    return box_faces(-half, half, dx, inward=False, open_top=False)


def _box_layers(size, dx: float, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of a lattice filling the box of side lengths `size` about the origin, cell
    centred at spacing size/round(size/dx) <= ~dx per axis, less than `depth` inside its
    surface; and each point's volume."""
    half = 0.5 * np.asarray(size, float)
    counts = [max(1, int(round(s / dx))) for s in size]
    spacing = np.asarray(size, float) / counts
    axes = [-h + (np.arange(c) + 0.5) * d for h, c, d in zip(half, counts, spacing, strict=True)]
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    inside_by = np.min(half - np.abs(x), axis=1)
    x = x[inside_by < depth]
    return x, np.full(len(x), float(np.prod(spacing)))


def _round_points(dim: int, r: float, dx: float) -> np.ndarray:
    """round(2 pi r / dx) points evenly on a circle of radius r, or round(4 pi r^2 / dx^2)
    on a Fibonacci lattice of a sphere (3D)."""
    if dim == 2:
        count = max(1, round(2 * math.pi * r / dx))
        theta = 2 * math.pi * np.arange(count) / count
        return r * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    count = max(1, round(4 * math.pi * r * r / (dx * dx)))
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = math.pi * (1 + 5**0.5) * k
    return r * np.stack([np.cos(azimuth) * np.sin(polar), np.cos(polar),
                         np.sin(azimuth) * np.sin(polar)], axis=1)


def _round_layers(dim: int, radius: float, dx: float, depth: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Concentric rings (2D) or Fibonacci shells (3D) at radii radius - (j + 1/2) dx, less
    than `depth` inside the surface, each at spacing ~dx along it (a point at the centre
    where the last radius falls below dx/2); and each point's volume (its layer's shell
    volume shared out)."""
    shape = "circle" if dim == 2 else "sphere"
    xs, volumes = [], []
    j = 0
    while j * dx < depth:
        outer, r = radius - j * dx, radius - (j + 0.5) * dx
        if r < 0.5 * dx:  # the core: one particle holds what is left of the disc or ball
            xs.append(np.zeros((1, dim)))
            volumes.append(np.array([body_volume(shape, (max(outer, 0.0),))]))
            break
        shell = body_volume(shape, (outer,)) - body_volume(shape, (outer - dx,))
        ring = _round_points(dim, r, dx)
        xs.append(ring)
        volumes.append(np.full(len(ring), shell / len(ring)))
        j += 1
    return np.concatenate(xs), np.concatenate(volumes)


def body_layers(shape: str, size: tuple[float, ...], dx: float, depth: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """A body made of boundary particles that carry pressure (boundary 'adami'): points
    about its centre filling its solid shape to `depth` inside its surface (a kernel
    support: the fluid beside it then sees a full support of particles), the outermost
    dx/2 inside the surface, as a wall's first layer is; with each point's volume [m^d]."""
    if shape in ("circle", "sphere"):
        return _round_layers(2 if shape == "circle" else 3, size[0], dx, depth)
    return _box_layers(size, dx, depth)


def principal_inertia(shape: str, size: tuple[float, ...], mass: float) -> np.ndarray:
    """Principal moments (Ixx, Iyy, Izz) of the solid shape about its centre (docs/theory.md
    section 12)."""
    if shape == "circle":
        return np.array([0.0, 0.0, 0.5 * mass * size[0] ** 2])
    if shape == "sphere":
        return np.full(3, 0.4 * mass * size[0] ** 2)
    if shape == "rectangle":
        w, h = size
        return np.array([0.0, 0.0, mass * (w * w + h * h) / 12.0])
    a, b, c = size
    return mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def body_gap(params: Parameters) -> float:
    """How far from a body's surface the fluid starts [m]: dx/2 beside bodies that carry
    pressure (boundary 'adami', whose outer particles sit dx/2 inside, so the lattice
    spacing runs on across the surface), dx beside the repulsive surface particles (the
    stand-off their force holds, as for tank walls)."""
    return 0.5 * params.dx if params.boundary == "adami" else params.dx


#: Points this fraction of the gap nearer than `gap` still count as at the gap: a lattice
#: point exactly dx/2 off a face that lies on the lattice's cell faces is computed a few
#: ulps nearer or farther, and was kept or removed by round-off, face by face.
GAP_ROUND_OFF = 1e-9


def near_body(x: np.ndarray, spec, gap: float) -> np.ndarray:
    """Points inside the body's solid shape or less than `gap` outside its surface (points
    at the gap to round-off are outside)."""
    offset = x - np.asarray(spec.center)
    gap = gap * (1.0 - GAP_ROUND_OFF)
    if spec.shape in ("circle", "sphere"):
        return np.linalg.norm(offset, axis=1) < spec.size[0] + gap
    half = 0.5 * np.asarray(spec.size) + gap
    return np.all(np.abs(offset) < half, axis=1)


def depth_below(top: float, x: np.ndarray, up: tuple[int, int]) -> np.ndarray:
    """Depth [m] of the points x (n, d) below the level `top` of the up axis (up = (axis,
    sign), from `Scene.up`)."""
    axis, sign = up
    return sign * (top - x[:, axis])


def box_top(box, up: tuple[int, int]) -> float:
    """The coordinate of the box's face on the up side (its free surface when hydrostatic)."""
    axis, sign = up
    return box.hi[axis] if sign > 0 else box.lo[axis]


def hydrostatic_density(params: Parameters, depth: np.ndarray) -> np.ndarray:
    """rho = rho0 [1 + rho0 |g| depth / B]^(1/gamma): the inverse Tait equation of state
    (docs/theory.md section 3)."""
    g = float(np.linalg.norm(params.gravity))
    return params.rho0 * (1.0 + params.rho0 * g * depth / params.B) ** (1.0 / params.gamma)


def tait_pressure(params: Parameters, rho: np.ndarray) -> np.ndarray:
    """p = B [(rho/rho0)^gamma - 1] + p_background (docs/theory.md section 2)."""
    return params.B * ((rho / params.rho0) ** params.gamma - 1.0) + params.p_background


def tank_layers(lo, hi, dx: float, layers: int, up: tuple[int, int] = (1, 1)) -> np.ndarray:
    """Dynamic boundary particles of the open-top tank [lo, hi]: the lattice lo + (i + 1/2)
    dx continued `layers` spacings beyond its floor and side walls, up to its top (the face
    on the `up` = (axis, sign) side, +y by default)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    outer_lo, outer_hi = _outer_box(lo, hi, layers * dx, up)
    x = lattice_points(outer_lo, outer_hi, dx)
    inside = np.all((x > lo) & (x < hi), axis=1)
    return x[~inside]


def wall_densities(params: Parameters, x: np.ndarray, fluid_boxes, reach: float,
                   up: tuple[int, int] = (1, 1)) -> np.ndarray:
    """Densities of wall particles at x: that of still water at the depth below the top of
    each hydrostatic fluid box over them (across the up axis within `reach`, the walls'
    depth), the deepest such; rho0 where none is."""
    depth = np.zeros(len(x))
    for box in fluid_boxes:
        if not box.hydrostatic:
            continue
        over = np.ones(len(x), bool)
        for k in range(x.shape[1]):
            if k != up[0]:
                over &= (x[:, k] >= box.lo[k] - reach) & (x[:, k] <= box.hi[k] + reach)
        depth = np.where(over, np.maximum(depth, depth_below(box_top(box, up), x, up)), depth)
    return hydrostatic_density(params, np.clip(depth, 0.0, None))


def build_particles(scene: Scene, params: Parameters) -> tuple[Particles, Bodies]:
    """All particles of the scene in one set, fluid first, then walls, then bodies."""
    scene.require_particles()
    dim, dx = scene.dim, scene.dx
    up = up_direction(params.gravity)
    m_fluid = params.rho0 * dx**dim
    xs, vs, rhos, ms, kinds, bids = [], [], [], [], [], []
    frames: list[Surface] = []

    def add(x, v, rho, m, kind, bid, frame):
        n = len(x)
        xs.append(x)
        vs.append(v)
        rhos.append(rho)
        ms.append(np.broadcast_to(m, (n,)).astype(float))
        kinds.append(np.full(n, kind, np.int8))
        bids.append(np.full(n, bid, np.int32))
        frames.append(frame)

    def no_frame(n):
        return Surface(*(np.zeros((n, dim)),) * 4, np.zeros((n, 2)), np.zeros(n, np.int8))

    for box in scene.fluid_boxes:
        x = lattice_points(box.lo, box.hi, dx)
        # a body displaces the fluid: none inside it or within its stand-off of its surface
        keep = np.ones(len(x), bool)
        for spec in scene.bodies:
            keep &= ~near_body(x, spec, body_gap(params))
        x = x[keep]
        v = np.tile(box.velocity, (len(x), 1))
        if box.hydrostatic:
            rho = hydrostatic_density(params, depth_below(box_top(box, up), x, up))
        else:
            rho = np.full(len(x), params.rho0)
        add(x, v, rho, m_fluid, FLUID, -1, no_frame(len(x)))
    for part in scene.fluid_particles:
        add(part.x, part.v, np.full(len(part.x), params.rho0), m_fluid, FLUID, -1,
            no_frame(len(part.x)))
    for tank in scene.tanks:
        if params.boundary in ("dbc", "adami"):  # layers a support deep
            layers = math.ceil(params.support / dx - 1e-9)
            x = tank_layers(tank.lo, tank.hi, dx, layers, up)
            rho = wall_densities(params, x, scene.fluid_boxes, layers * dx, up)
            add(x, np.zeros((len(x), dim)), rho, m_fluid, WALL, -1, no_frame(len(x)))
            continue
        # the open top stays where it was asked for
        lo, hi = _outer_box(np.asarray(tank.lo), np.asarray(tank.hi), dx, up)
        walls = box_faces(lo, hi, dx, inward=True, open_top=True, up=up)
        n = len(walls.x)
        add(walls.x, np.zeros((n, dim)), np.full(n, params.rho0), m_fluid, WALL, -1, walls)

    nb = len(scene.bodies)
    body_mass, inertia, radius = np.zeros(nb), np.zeros((nb, 3)), np.zeros(nb)
    centers, velocities, omegas = np.zeros((nb, dim)), np.zeros((nb, dim)), np.zeros((nb, 3))
    offsets = []
    for b, spec in enumerate(scene.bodies):
        mass = spec.density * body_volume(spec.shape, spec.size)
        if params.boundary == "adami":
            points, volumes = body_layers(spec.shape, spec.size, dx, params.support)
            frameless = no_frame(len(points))  # no Monaghan force: no frame to carry
            surface = Surface(points, frameless.normal, frameless.tangent1,
                              frameless.tangent2, frameless.spacing, frameless.curved)
            # pressure neighbours of the fluid: each particle the mass of the fluid its
            # volume would hold; the body's own mass and inertia are those of its solid
            particle_mass = params.rho0 * volumes
        else:
            surface = body_surface(spec.shape, spec.size, dx)
            particle_mass = mass / len(surface.x)
        body_mass[b] = mass
        inertia[b] = principal_inertia(spec.shape, spec.size, mass)
        centers[b] = spec.center
        velocities[b] = spec.velocity
        if dim == 2:
            omegas[b, 2] = spec.angular_velocity[0]
        else:
            omegas[b] = spec.angular_velocity  # body frame = lab frame at the start
        radius[b] = float(np.linalg.norm(surface.x, axis=1).max())
        n = len(surface.x)
        moved = Surface(surface.x + np.asarray(spec.center), surface.normal, surface.tangent1,
                        surface.tangent2, surface.spacing, surface.curved)
        omega_lab = omegas[b] if dim == 3 else np.array([0.0, 0.0, omegas[b, 2]])
        v = np.asarray(spec.velocity) + np.cross(omega_lab, _pad3(surface.x))[:, :dim]
        add(moved.x, v, np.full(n, params.rho0), particle_mass, BODY, b, moved)
        offsets.append(surface)

    frame = _join(frames)
    particles = Particles(
        x=np.ascontiguousarray(np.concatenate(xs), dtype=np.float64),
        v=np.ascontiguousarray(np.concatenate(vs), dtype=np.float64),
        rho=np.concatenate(rhos).astype(np.float64),
        p=np.zeros(sum(len(x) for x in xs)),
        m=np.concatenate(ms),
        kind=np.concatenate(kinds),
        body_id=np.concatenate(bids),
        normal=frame.normal.astype(np.float64),
        tangent1=frame.tangent1.astype(np.float64),
        tangent2=frame.tangent2.astype(np.float64),
        spacing=frame.spacing.astype(np.float64),
        curved=frame.curved.astype(np.int8),
    )
    particles.p[:] = tait_pressure(params, particles.rho)
    n_total = particles.n
    body_offset = np.zeros((n_total, dim))
    body_normal, body_t1, body_t2 = (np.zeros((n_total, dim)) for _ in range(3))
    for b, surface in enumerate(offsets):
        sel = particles.body_id == b
        body_offset[sel] = surface.x
        body_normal[sel] = surface.normal
        body_t1[sel] = surface.tangent1
        body_t2[sel] = surface.tangent2
    quaternion = np.zeros((nb, 4))
    quaternion[:, 0] = 1.0
    bodies = Bodies(
        mass=body_mass,
        inertia=inertia,
        center=centers,
        velocity=velocities,
        angle=np.zeros(nb),
        quaternion=quaternion,
        omega=omegas,
        fixed=np.array([s.fixed for s in scene.bodies], dtype=bool),
        radius=radius,
        offset=body_offset,
        offset_normal=body_normal,
        offset_tangent1=body_t1,
        offset_tangent2=body_t2,
        force=np.zeros((nb, dim)),
        torque=np.zeros((nb, 3)),
        contact_force=np.zeros((nb, dim)),
        contact_torque=np.zeros((nb, 3)),
    )
    return particles, bodies


def _pad3(x: np.ndarray) -> np.ndarray:
    if x.shape[1] == 3:
        return x
    return np.concatenate([x, np.zeros((len(x), 1))], axis=1)


def default_domain(particles: Particles, params: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """Domain bounds: the scene's bounding box, widened by 2 supports and 10% of its extent,
    with half its height again above (room for splashes). Periodic axes keep the given bounds."""
    lo = particles.x.min(axis=0)
    hi = particles.x.max(axis=0)
    extent = np.maximum(hi - lo, params.dx)
    margin = 2 * params.support + 0.1 * extent
    lo, hi = lo - margin, hi + margin
    axis, sign = up_direction(params.gravity)
    if sign > 0:
        hi[axis] += 0.5 * extent[axis]
    else:
        lo[axis] -= 0.5 * extent[axis]
    if params.domain is not None:
        given_lo, given_hi = (np.asarray(b, float) for b in params.domain)
        return given_lo, given_hi
    return lo, hi


# ---------------------------------------------------------------------- checks before building
# `Scene.resolve` calls `check_geometry` before anything is allocated, so that shapes in
# conflict are refused by name instead of running. The rules (docs: the scene model):
# - a fluid box's particles sit at lo + (i + 1/2) dx, round((hi - lo)/dx) along each axis,
#   so a box may fill a tank flush up to its faces: its particles sit dx/2 inside them (less
#   where the box is not a whole number of spacings across: as near as on the face), the
#   walls dx beyond. When the scene has tanks, every fluid particle must lie inside a
#   tank's walled faces or on them, never beyond (in a wall, below the floor, outside);
#   above the open face is allowed (a drop falling in);
# - fluid boxes may share faces, not volume (their particles would be duplicated); placed
#   fluid particles must not coincide (closer than COINCIDENT dx), and must lie apart from
#   the boxes and the bodies (particles placed closer than a lattice, as in a perturbed
#   lattice, are the user's to place);
# - a body must lie inside a tank's walled faces (touching one is allowed: resting on the
#   floor), and bodies must not overlap one another;
# - tanks, walls included, must not overlap or touch (their wall particles would coincide).
AXES = "xyz"
#: Slack of the geometric checks [in units of dx], for coordinates rounded by hand.
TOLERANCE = 1e-6
#: Placed particles closer than this [in units of dx] coincide: no direction between them.
COINCIDENT = 1e-6
#: Lattice layers per axis beyond which a shape is refused outright (1e12: no memory holds
#: it, and float64 can no longer count the layers exactly much beyond).
MAX_LAYERS = 1e12


def lattice_counts(lo, hi, dx: float) -> list[int]:
    """Particles per axis of the lattice `lattice_points` puts in [lo, hi]."""
    return [max(1, int(round((b - a) / dx))) for a, b in zip(lo, hi, strict=True)]


def _outer_box(lo, hi, depth: float, up: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The box [lo - depth, hi + depth] of a tank with its walls, open on the `up` side."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    outer_lo, outer_hi = lo - depth, hi + depth
    axis, sign = up
    if sign > 0:
        outer_hi[axis] = hi[axis]
    else:
        outer_lo[axis] = lo[axis]
    return outer_lo, outer_hi


def _fmt(point) -> str:
    return "(" + ", ".join(f"{float(c):.6g}" for c in point) + ")"


def _refuse(name: str, value, problem: str) -> ValueError:
    return ValueError(f"{name}={value!r} is not valid: {problem}")


def _layers(name: str, value, size: float, dx: float, axis: int) -> int:
    layers = size / dx
    if layers > MAX_LAYERS:
        raise _refuse(name, value, f"it is {size:g} m along {AXES[axis]}, {layers:.3g} "
                      f"spacings of dx = {dx:g} m: expected at most {MAX_LAYERS:g}")
    return int(round(layers))


def _face_name(tank: int, axis: int, side: int, up: tuple[int, int]) -> str:
    if axis == up[0]:
        return f"the floor of tank[{tank}]"
    return f"the {'lower' if side < 0 else 'upper'} {AXES[axis]} wall of tank[{tank}]"


def _tank_faces(tank, up):
    """(axis, side, face coordinate) of the tank's walled faces."""
    for axis in range(len(tank.lo)):
        for side, face in ((-1, tank.lo[axis]), (1, tank.hi[axis])):
            if (axis, side) != up:
                yield axis, side, face


def _containment(lo, hi, tanks, up, inset: float, tol: float):
    """For points spanning [lo, hi] (extents (d,)): None if inside some tank, at least
    `inset` inside each walled face; else (tank index, axis, side, face, how far beyond)
    for the tank they miss least."""
    best = None
    for t, tank in enumerate(tanks):
        misses = []
        for axis, side, face in _tank_faces(tank, up):
            reach = lo[axis] if side < 0 else hi[axis]
            beyond = (face + inset - reach) if side < 0 else (reach - (face - inset))
            if beyond > tol:
                misses.append((beyond, axis, side, face))
        if not misses:
            return None
        total = sum(m[0] for m in misses)
        worst = max(misses)
        if best is None or total < best[0]:
            best = (total, t, worst[1], worst[2], worst[3], worst[0])
    return best[1:]


def _describe_miss(what: str, lo, hi, miss, tanks, up, wall_depth: float, dx: float,
                   rule: str, into: str = "reaching into") -> str:
    """Where points spanning [lo, hi] miss the tank `miss` names: outside it, below its
    floor, or into one of its walls."""
    t, axis, side, face, _ = miss
    tank = tanks[t]
    reach = lo[axis] if side < 0 else hi[axis]
    far = hi[axis] if side < 0 else lo[axis]
    wall_far = face - wall_depth if side < 0 else face + wall_depth
    a = AXES[axis]
    beyond_wall = (far < wall_far) if side < 0 else (far > wall_far)
    beyond_face = (far < face) if side < 0 else (far > face)
    inside = f"(its inside {_fmt(tank.lo)} .. {_fmt(tank.hi)})"
    if beyond_face and axis == up[0] and side < 0:  # all of it under the floor's face
        where = f"below the floor of tank[{t}] {inside}"
    elif beyond_wall or beyond_face:
        where = f"outside tank[{t}] {inside}"
    else:
        where = f"{into} {_face_name(t, axis, side, up)}"
    # the nearest wall particles: dx beyond the face (repulsive walls), dx/2 (the lattice
    # continued, boundary='dbc', whose walls reach deeper than dx)
    gap = dx if wall_depth <= dx * (1.0 + 1e-9) else 0.5 * dx
    wall = face - gap if side < 0 else face + gap
    return (f"{what}, {where}: along {a} to {reach:.6g} m, beyond the face at {a} = "
            f"{face:.6g} m (wall particles at {a} = {wall:.6g} m); {rule}")


FLUID_RULE = ("expected fluid particles inside a tank's walled faces or on them (a box may "
              "fill a tank up to its faces: its particles then sit about dx/2 inside, the "
              "walls' first particles dx/2 beyond, dx with boundary='repulsive')")
BODY_RULE = "expected a body inside a tank's walled faces (touching one is allowed)"


def check_geometry(scene: Scene, wall_depth: float) -> None:
    """Refuse shapes in conflict, before any particle is made (the rules above).

    `wall_depth` [m] is how far the tanks' wall particles reach beyond their faces (dx for
    repulsive walls, the dynamic boundary particles' layers for 'dbc'). Raises ValueError
    naming the objects (fluid_box[i], fluid_particles[i], tank[i], body[i]) and the overlap.
    """
    dx, dim = scene.dx, scene.dim
    tol = TOLERANCE * dx
    up = scene.up() if scene.tanks or any(b.hydrostatic for b in scene.fluid_boxes) else (1, 1)
    tanks = scene.tanks
    for t, tank in enumerate(tanks):
        for axis in range(dim):
            size = tank.hi[axis] - tank.lo[axis]
            _layers(f"tank[{t}]", (tank.lo, tank.hi), size, dx, axis)
            if size < dx - tol:
                raise _refuse(f"tank[{t}]", (tank.lo, tank.hi),
                              f"it is {size:g} m along {AXES[axis]}: expected at least "
                              f"dx = {dx:g} m inside")
    outer = [_outer_box(tank.lo, tank.hi, wall_depth, up) for tank in tanks]
    for i in range(len(tanks)):
        for j in range(i + 1, len(tanks)):
            lo = np.maximum(outer[i][0], outer[j][0])
            hi = np.minimum(outer[i][1], outer[j][1])
            if np.all(hi - lo > -tol):
                raise _refuse(f"tank[{j}]", (tanks[j].lo, tanks[j].hi),
                              f"it overlaps tank[{i}] ({_fmt(tanks[i].lo)} .. "
                              f"{_fmt(tanks[i].hi)}), walls included, over {_fmt(lo)} .. "
                              f"{_fmt(hi)}: expected tanks apart, their walls not touching")

    # fluid boxes: their lattices' extents
    lattices = []
    for i, box in enumerate(scene.fluid_boxes):
        name, value = f"fluid_box[{i}]", (box.lo, box.hi)
        counts = []
        for axis in range(dim):
            size = box.hi[axis] - box.lo[axis]
            count = _layers(name, value, size, dx, axis)
            if count == 0:
                raise _refuse(name, value, f"it is {size:g} m along {AXES[axis]}, less than "
                              f"dx/2 = {0.5 * dx:g} m: it holds no layer of particles; "
                              "expected a box at least dx/2 across, or a smaller dx")
            counts.append(count)
        lo = np.asarray(box.lo)
        first = lo + 0.5 * dx
        last = lo + (np.asarray(counts) - 0.5) * dx
        cells_hi = lo + np.asarray(counts) * dx
        lattices.append((name, value, first, last, lo, cells_hi))
    for i, (name_i, value_i, _, _, lo_i, hi_i) in enumerate(lattices):
        for name_j, value_j, _, _, lo_j, hi_j in lattices[i + 1:]:
            lo = np.maximum(lo_i, lo_j)
            hi = np.minimum(hi_i, hi_j)
            if np.all(hi - lo > tol):
                raise _refuse(name_j, value_j, f"it overlaps {name_i} {value_i!r} over "
                              f"{_fmt(lo)} .. {_fmt(hi)}: their particles would be there "
                              "twice; expected fluid boxes that share at most a face")
    if tanks:
        for name, value, first, last, _, _ in lattices:
            miss = _containment(first, last, tanks, up, 0.0, tol)
            if miss is not None:
                what = "its particles span " + _fmt(first) + " .. " + _fmt(last)
                raise _refuse(name, value, _describe_miss(what, first, last, miss, tanks, up,
                                                          wall_depth, dx, FLUID_RULE))
    _check_fluid_particles(scene, lattices, tanks, up, wall_depth, tol)
    _check_bodies(scene, tanks, up, wall_depth, tol)


def body_extent(spec) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box [lo, hi] of a body's solid shape at its start [m]."""
    centre = np.asarray(spec.center, float)
    half = spec.size[0] if spec.shape in ("circle", "sphere") else 0.5 * np.asarray(spec.size)
    return centre - half, centre + half


def _bodies_overlap(a, b, tol: float) -> bool:
    round_a, round_b = (s.shape in ("circle", "sphere") for s in (a, b))
    ca, cb = np.asarray(a.center, float), np.asarray(b.center, float)
    if round_a and round_b:
        return float(np.linalg.norm(ca - cb)) < a.size[0] + b.size[0] - tol
    if not round_a and not round_b:
        lo_a, hi_a = body_extent(a)
        lo_b, hi_b = body_extent(b)
        return bool(np.all(np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b) > tol))
    ball, box = (a, b) if round_a else (b, a)
    lo, hi = body_extent(box)
    nearest = np.clip(np.asarray(ball.center, float), lo, hi)
    return float(np.linalg.norm(nearest - np.asarray(ball.center))) < ball.size[0] - tol


def _describe_body(b: int, spec) -> tuple[str, tuple]:
    size = spec.size[0] if spec.shape in ("circle", "sphere") else spec.size
    return f"body[{b}]", (spec.shape, spec.center, size)


def _check_bodies(scene: Scene, tanks, up, wall_depth: float, tol: float) -> None:
    for b, spec in enumerate(scene.bodies):
        name, value = _describe_body(b, spec)
        lo, hi = body_extent(spec)
        if tanks:
            miss = _containment(lo, hi, tanks, up, 0.0, tol)
            if miss is not None:
                what = f"its solid spans {_fmt(lo)} .. {_fmt(hi)}"
                raise _refuse(name, value, _describe_miss(what, lo, hi, miss, tanks, up,
                                                          wall_depth, scene.dx, BODY_RULE,
                                                          into="cutting"))
        for a in range(b):
            if _bodies_overlap(scene.bodies[a], spec, tol):
                other = _describe_body(a, scene.bodies[a])
                raise _refuse(name, value, f"it overlaps {other[0]} {other[1]!r}: expected "
                              "bodies apart (touching is allowed)")


def _check_fluid_particles(scene: Scene, lattices, tanks, up, wall_depth: float,
                           tol: float) -> None:
    dx = scene.dx
    parts = [(i, part.x) for i, part in enumerate(scene.fluid_particles) if len(part.x)]
    for i, x in parts:
        name = f"fluid_particles[{i}]"
        if tanks:
            inside_any = np.zeros(len(x), bool)
            for tank in tanks:
                inside = np.ones(len(x), bool)
                for axis, side, face in _tank_faces(tank, up):
                    inside &= (x[:, axis] >= face - tol) if side < 0 else (x[:, axis] <= face + tol)
                inside_any |= inside
            if not inside_any.all():
                row = int(np.flatnonzero(~inside_any)[0])
                miss = _containment(x[row], x[row], tanks, up, 0.0, tol)
                what = f"row {row} at {_fmt(x[row])}"
                raise _refuse(name, f"{len(x)} particles",
                              _describe_miss(what, x[row], x[row], miss, tanks, up,
                                             wall_depth, dx, FLUID_RULE))
        for box_name, value, _, _, lo, hi in lattices:
            inside = np.all((x > lo + tol) & (x < hi - tol), axis=1)
            if inside.any():
                row = int(np.flatnonzero(inside)[0])
                raise _refuse(name, f"{len(x)} particles",
                              f"row {row} at {_fmt(x[row])} lies inside {box_name} "
                              f"{value!r}, whose lattice already fills that place; expected "
                              "placed particles apart from the fluid boxes")
        for b, spec in enumerate(scene.bodies):
            near = near_body(x, spec, dx - tol)
            if near.any():
                row = int(np.flatnonzero(near)[0])
                raise _refuse(name, f"{len(x)} particles",
                              f"row {row} at {_fmt(x[row])} lies inside body[{b}] or within "
                              f"dx = {dx:g} m of its surface; expected placed particles "
                              "clear of the bodies (bodies displace fluid boxes only)")


def check_placed_particles(scene: Scene, x: np.ndarray) -> None:
    """Refuse placed fluid particles x (n, d), about to be added to the scene, that coincide
    (closer than COINCIDENT dx) with one another or with those placed before (once, when
    they are added: about 3 s per million particles in 3D)."""
    dx = scene.dx
    arrays = [part.x for part in scene.fluid_particles] + [x]
    owner = np.concatenate([np.full(len(a), i) for i, a in enumerate(arrays)])
    row = np.concatenate([np.arange(len(a)) for a in arrays])
    every = np.concatenate(arrays)
    pair = closest_pair_within(every, COINCIDENT * dx, cell=0.5 * dx)
    if pair is not None:
        a, b = pair
        distance = float(np.linalg.norm(every[a] - every[b]))
        raise _refuse(f"fluid_particles[{owner[b]}]", f"{len(arrays[owner[b]])} particles",
                      f"row {row[b]} at {_fmt(every[b])} is {distance:.3g} m from "
                      f"fluid_particles[{owner[a]}] row {row[a]} at {_fmt(every[a])}; "
                      f"expected particles that do not coincide (at least {COINCIDENT:g} dx = "
                      f"{COINCIDENT * dx:.3g} m apart: coincident particles have no direction "
                      "between them)")


def closest_pair_within(x: np.ndarray, radius: float,
                        cell: float | None = None) -> tuple[int, int] | None:
    """A pair (a, b), a < b, of the points x (n, d) closer than `radius`, the one with the
    lowest b then a; None if there is none. Cells of side max(radius, cell) hashed in sorted
    order, so O(3^d n m) for at most m points in a cell."""
    n, dim = x.shape
    if n < 2:
        return None
    side = radius if cell is None else max(radius, cell)
    cell = np.floor((x - x.min(axis=0)) / side).astype(np.int64)
    dims = cell.max(axis=0) + 3
    if float(np.prod(dims.astype(float))) > 2.0**62:  # too sparse to key: compare all
        order = np.argsort(x[:, 0], kind="stable")
        for s in range(1, n):
            a, b = order[:-s], order[s:]
            near = np.abs(x[b, 0] - x[a, 0]) < radius
            if not near.any():
                return None
            close = near & (np.linalg.norm(x[b] - x[a], axis=1) < radius)
            if close.any():
                k = np.flatnonzero(close)
                pairs = np.sort(np.stack([a[k], b[k]], axis=1), axis=1)
                best = np.lexsort((pairs[:, 0], pairs[:, 1]))[0]
                return int(pairs[best, 0]), int(pairs[best, 1])
        return None
    key = np.ravel_multi_index(tuple((cell + 1).T), tuple(dims))
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    start = np.searchsorted(sorted_key, sorted_key, side="left")
    most = int((np.searchsorted(sorted_key, sorted_key, side="right") - start).max())
    found = []
    for offset in np.ndindex(*(3,) * dim):
        shift = np.ravel_multi_index(tuple(np.asarray(offset)), tuple(dims)) - \
            np.ravel_multi_index((1,) * dim, tuple(dims))
        target = key + shift
        lo = np.searchsorted(sorted_key, target, side="left")
        hi = np.searchsorted(sorted_key, target, side="right")
        for m in range(most):
            has = lo + m < hi
            if not has.any():
                break
            a = np.flatnonzero(has)
            b = order[lo[a] + m]
            keep = b > a
            a, b = a[keep], b[keep]
            close = np.linalg.norm(x[a] - x[b], axis=1) < radius
            found.extend(zip(a[close].tolist(), b[close].tolist(), strict=True))
    if not found:
        return None
    a, b = min(found, key=lambda ab: (ab[1], ab[0]))
    return a, b


# ---------------------------------------------------------------------- counting
#: Lattice points near a body counted one by one up to this many; a volume estimate beyond.
EXACT_DISPLACED = 2_000_000


def _face_points(edges: list[float], dx: float) -> int:
    """Points `_face` puts on a face with edges of these lengths."""
    return math.prod(max(1, math.ceil(e / dx - 1e-9)) + 1 for e in edges)


def _box_surface_points(lo, hi, dx: float, open_face: tuple[int, int] | None) -> int:
    size = np.asarray(hi, float) - np.asarray(lo, float)
    dim = len(size)
    total = 0
    for axis in range(dim):
        edges = [float(size[a]) for a in range(dim) if a != axis]
        for side in (-1, 1):
            if open_face != (axis, side):
                total += _face_points(edges, dx)
    return total


def _inside_count(outer_lo: float, count: int, dx: float, lo: float, hi: float) -> int:
    """How many of outer_lo + (i + 1/2) dx, i < count, lie strictly inside (lo, hi)."""
    if count <= 1_000_000:
        c = outer_lo + (np.arange(count) + 0.5) * dx
        return int(np.count_nonzero((c > lo) & (c < hi)))
    first = max(0, math.floor((lo - outer_lo) / dx - 0.5) + 1)
    last = min(count - 1, math.ceil((hi - outer_lo) / dx - 0.5) - 1)
    return max(0, last - first + 1)


def _displaced(box, counts, bodies, dx: float, gap: float) -> int:
    """Lattice points of a fluid box that the bodies displace (`near_body` within gap)."""
    lo = np.asarray(box.lo, float)
    counts = np.asarray(counts)
    index_sets = []
    estimate = 0.0
    for spec in bodies:
        blo, bhi = body_extent(spec)
        first = np.clip(np.floor((blo - gap - lo) / dx - 0.5).astype(np.int64), 0, counts)
        last = np.clip(np.ceil((bhi + gap - lo) / dx - 0.5).astype(np.int64) + 1, 0, counts)
        span = last - first
        if np.any(span <= 0):
            continue
        if math.prod(int(s) for s in span) > EXACT_DISPLACED:
            grown = ((spec.size[0] + gap,) if spec.shape in ("circle", "sphere")
                     else tuple(s + 2 * gap for s in spec.size))
            estimate += body_volume(spec.shape, grown) / dx ** len(lo)
            continue
        axes = [np.arange(f, l) for f, l in zip(first, last, strict=True)]
        grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        near = near_body(lo + (grid + 0.5) * dx, spec, gap)
        index_sets.append(np.ravel_multi_index(tuple(grid[near].T), tuple(counts)))
    exact = len(np.unique(np.concatenate(index_sets))) if index_sets else 0
    return min(int(math.prod(int(c) for c in counts)), exact + int(round(estimate)))


def count_particles(scene: Scene, params: Parameters) -> dict[str, int]:
    """{'fluid', 'wall', 'body'}: how many particles `build_particles` makes of the scene,
    computed from the shapes without making them (exact, but for fluid displaced by a body
    whose neighbourhood spans more than EXACT_DISPLACED lattice points: a volume estimate)."""
    dx, dim = scene.dx, scene.dim
    up = up_direction(params.gravity)
    fluid = 0
    for box in scene.fluid_boxes:
        counts = lattice_counts(box.lo, box.hi, dx)
        fluid += math.prod(counts) - _displaced(box, counts, scene.bodies, dx,
                                                body_gap(params))
    fluid += sum(len(part.x) for part in scene.fluid_particles)
    wall = 0
    for tank in scene.tanks:
        if params.boundary in ("dbc", "adami"):  # layers a support deep
            layers = math.ceil(params.support / dx - 1e-9)
            outer_lo, outer_hi = _outer_box(tank.lo, tank.hi, layers * dx, up)
            counts = lattice_counts(outer_lo, outer_hi, dx)
            inside = math.prod(_inside_count(outer_lo[k], counts[k], dx, tank.lo[k],
                                             tank.hi[k]) for k in range(dim))
            wall += math.prod(counts) - inside
        else:
            lo, hi = _outer_box(tank.lo, tank.hi, dx, up)
            wall += _box_surface_points(lo, hi, dx, up)
    body = 0
    for spec in scene.bodies:
        if params.boundary == "adami":
            body += len(body_layers(spec.shape, spec.size, dx, params.support)[0])
        elif spec.shape == "circle":
            body += max(8, math.ceil(2 * math.pi * spec.size[0] / dx - 1e-9))
        elif spec.shape == "sphere":
            body += max(20, math.ceil(4 * math.pi * spec.size[0] ** 2 / dx**2 - 1e-9))
        else:
            half = 0.5 * np.asarray(spec.size)
            body += _box_surface_points(-half, half, dx, None)
    return {"fluid": fluid, "wall": wall, "body": body}
