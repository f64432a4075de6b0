"""From shapes to particles: fluid lattices, tank walls, rigid-body surfaces.

Spacing choices (SI units):
- fluid: a Cartesian lattice of spacing dx, particles at lo + (i + 1/2) dx, mass rho0 dx^d;
- walls: a tank's wall particles sit one spacing dx outside its given faces (floor at
  lo[1] - dx, side walls at lo - dx and hi + dx): the repulsive force holds the first fluid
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
from .scene import Parameters, Scene, body_volume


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
    axes = []
    for a, b in zip(lo, hi, strict=True):
        count = max(1, int(round((b - a) / dx)))
        axes.append(a + (np.arange(count) + 0.5) * dx)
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


def box_faces(lo, hi, dx: float, inward: bool, open_top: bool) -> Surface:
    """Faces of the box [lo, hi]: normals inward (tank) or outward (body); y is vertical."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim = len(lo)
    size = hi - lo
    faces = []
    for axis in range(dim):
        others = [a for a in range(dim) if a != axis]
        edges = [_unit(a, dim) * size[a] for a in others]
        for side, plane in ((-1.0, lo[axis]), (1.0, hi[axis])):
            if open_top and axis == 1 and side > 0:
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


def near_body(x: np.ndarray, spec, gap: float) -> np.ndarray:
    """Points inside the body's solid shape or less than `gap` outside its surface."""
    offset = x - np.asarray(spec.center)
    if spec.shape in ("circle", "sphere"):
        return np.linalg.norm(offset, axis=1) < spec.size[0] + gap
    half = 0.5 * np.asarray(spec.size) + gap
    return np.all(np.abs(offset) < half, axis=1)


def hydrostatic_density(params: Parameters, depth: np.ndarray) -> np.ndarray:
    """rho = rho0 [1 + rho0 |g| depth / B]^(1/gamma): the inverse Tait equation of state
    (docs/theory.md section 3)."""
    g = float(np.linalg.norm(params.gravity))
    return params.rho0 * (1.0 + params.rho0 * g * depth / params.B) ** (1.0 / params.gamma)


def tait_pressure(params: Parameters, rho: np.ndarray) -> np.ndarray:
    """p = B [(rho/rho0)^gamma - 1] + p_background (docs/theory.md section 2)."""
    return params.B * ((rho / params.rho0) ** params.gamma - 1.0) + params.p_background


def tank_layers(lo, hi, dx: float, layers: int) -> np.ndarray:
    """Dynamic boundary particles of the open-top tank [lo, hi]: the lattice lo + (i + 1/2)
    dx continued `layers` spacings beyond its floor and side walls, up to its top."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    outer_lo, outer_hi = lo - layers * dx, hi + layers * dx
    outer_hi[1] = hi[1]  # open top
    x = lattice_points(outer_lo, outer_hi, dx)
    inside = np.all((x > lo) & (x < hi), axis=1)
    return x[~inside]


def wall_densities(params: Parameters, x: np.ndarray, fluid_boxes, reach: float) -> np.ndarray:
    """Densities of wall particles at x: that of still water at the depth below the top of
    each hydrostatic fluid box over them (horizontally within `reach`, the walls' depth),
    the deepest such; rho0 where none is."""
    depth = np.zeros(len(x))
    for box in fluid_boxes:
        if not box.hydrostatic:
            continue
        over = np.ones(len(x), bool)
        for k in range(x.shape[1]):
            if k != 1:
                over &= (x[:, k] >= box.lo[k] - reach) & (x[:, k] <= box.hi[k] + reach)
        depth = np.where(over, np.maximum(depth, box.hi[1] - x[:, 1]), depth)
    return hydrostatic_density(params, np.clip(depth, 0.0, None))


def build_particles(scene: Scene, params: Parameters) -> tuple[Particles, Bodies]:
    """All particles of the scene in one set, fluid first, then walls, then bodies."""
    dim, dx = scene.dim, scene.dx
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
        # a body displaces the fluid: none inside it or within dx of its surface (the
        # repulsive force's stand-off, as for tank walls)
        keep = np.ones(len(x), bool)
        for spec in scene.bodies:
            keep &= ~near_body(x, spec, dx)
        x = x[keep]
        v = np.tile(box.velocity, (len(x), 1))
        if box.hydrostatic:
            rho = hydrostatic_density(params, box.hi[1] - x[:, 1])
        else:
            rho = np.full(len(x), params.rho0)
        add(x, v, rho, m_fluid, FLUID, -1, no_frame(len(x)))
    for part in scene.fluid_particles:
        add(part.x, part.v, np.full(len(part.x), params.rho0), m_fluid, FLUID, -1,
            no_frame(len(part.x)))
    for tank in scene.tanks:
        if params.boundary == "dbc":
            layers = math.ceil(params.support / dx - 1e-9)
            x = tank_layers(tank.lo, tank.hi, dx, layers)
            rho = wall_densities(params, x, scene.fluid_boxes, layers * dx)
            add(x, np.zeros((len(x), dim)), rho, m_fluid, WALL, -1, no_frame(len(x)))
            continue
        lo, hi = np.asarray(tank.lo) - dx, np.asarray(tank.hi) + dx
        hi[1] = tank.hi[1]  # the open top stays where it was asked for
        walls = box_faces(lo, hi, dx, inward=True, open_top=True)
        n = len(walls.x)
        add(walls.x, np.zeros((n, dim)), np.full(n, params.rho0), m_fluid, WALL, -1, walls)

    nb = len(scene.bodies)
    body_mass, inertia, radius = np.zeros(nb), np.zeros((nb, 3)), np.zeros(nb)
    centers, velocities, omegas = np.zeros((nb, dim)), np.zeros((nb, dim)), np.zeros((nb, 3))
    offsets = []
    for b, spec in enumerate(scene.bodies):
        surface = body_surface(spec.shape, spec.size, dx)
        mass = spec.density * body_volume(spec.shape, spec.size)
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
        add(moved.x, v, np.full(n, params.rho0), mass / n, BODY, b, moved)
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
    hi[1] += 0.5 * extent[1]
    if params.domain is not None:
        given_lo, given_hi = (np.asarray(b, float) for b in params.domain)
        return given_lo, given_hi
    return lo, hi
