"""The particle state both backends share: one set of arrays for fluid, wall and body particles.

Shapes: N particles, d = dim. All arrays are float64 on the host; a backend may keep its own
copy in another precision or on the device. Kinds are `FLUID`, `WALL`, `BODY`; a particle
that left the domain with `on_leave='drop'` becomes `LOST` and takes no further part.

Boundary particles (walls and bodies) carry a surface frame for the Monaghan (2005)
repulsive force: the unit `normal` pointing into the fluid, unit tangents `tangent1`,
`tangent2` (3D) with the lattice spacing along each in `spacing`, and `curved` = 1 where the
tangential weight is taken of the whole tangential distance (curved body surfaces, edges
and corners) instead of the product of the per-direction weights (flat lattices).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

FLUID, WALL, BODY, LOST = 0, 1, 2, 3
KIND_NAMES = {FLUID: "fluid", WALL: "wall", BODY: "body", LOST: "lost"}


@dataclass
class Particles:
    x: np.ndarray  # (N, d) position [m]
    v: np.ndarray  # (N, d) velocity [m/s]
    rho: np.ndarray  # (N,) density [kg/m^3]
    p: np.ndarray  # (N,) pressure [Pa]
    m: np.ndarray  # (N,) mass [kg] (per metre of depth in 2D)
    kind: np.ndarray  # (N,) int8: FLUID, WALL, BODY, LOST
    body_id: np.ndarray  # (N,) int32: body index, -1 for non-body particles
    normal: np.ndarray  # (N, d) unit normal into the fluid (boundary particles), else 0
    tangent1: np.ndarray  # (N, d) unit tangent of the surface lattice
    tangent2: np.ndarray  # (N, d) second unit tangent (3D), else 0
    spacing: np.ndarray  # (N, 2) lattice spacing along tangent1, tangent2 [m]
    curved: np.ndarray  # (N,) int8: 1 = weight of the whole tangential distance

    @property
    def n(self) -> int:
        return len(self.m)

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    def copy(self) -> Particles:
        return Particles(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))


@dataclass
class Bodies:
    """Rigid bodies: mass properties from the solid shape, motion state, body-frame geometry.

    nb bodies. Orientation is an angle about z in 2D and a unit quaternion (w, x, y, z) in 3D;
    `omega` is the angular velocity in the body frame (2D uses only its z component, which is
    the same in both frames). `inertia` holds the principal moments (2D: only [:, 2] = Izz).
    Each body particle k keeps its offset, normal and tangents in the body frame, so the
    body can be moved rigidly: r_k = R + Q(q) offset_k.
    """

    mass: np.ndarray  # (nb,) [kg]
    inertia: np.ndarray  # (nb, 3) principal moments of inertia [kg m^2]
    center: np.ndarray  # (nb, d) centre of mass R [m]
    velocity: np.ndarray  # (nb, d) V [m/s]
    angle: np.ndarray  # (nb,) rotation about z [rad] (2D)
    quaternion: np.ndarray  # (nb, 4) orientation (3D), (1, 0, 0, 0) at start
    omega: np.ndarray  # (nb, 3) angular velocity, body frame [rad/s]
    fixed: np.ndarray  # (nb,) bool: held still, force still reported
    radius: np.ndarray  # (nb,) largest distance of a body particle from R [m]
    offset: np.ndarray  # (N, d) body-frame offset of each particle from R (0 elsewhere)
    offset_normal: np.ndarray  # (N, d) body-frame normal
    offset_tangent1: np.ndarray  # (N, d)
    offset_tangent2: np.ndarray  # (N, d)
    force: np.ndarray  # (nb, d) hydrodynamic force: sum_k m_k f_k from the fluid [N]
    torque: np.ndarray  # (nb, 3) hydrodynamic torque about R, lab frame [N m]
    contact_force: np.ndarray  # (nb, d) force from walls and other bodies [N]
    contact_torque: np.ndarray  # (nb, 3) [N m]

    @property
    def n(self) -> int:
        return len(self.mass)

    def copy(self) -> Bodies:
        return Bodies(**{f.name: getattr(self, f.name).copy() for f in fields(self)})
