"""The Monaghan (2005) repulsive boundary law (docs/theory.md section 6.2) and its flat-wall
behaviour."""

from __future__ import annotations

import numpy as np
import pytest

from twinsph.geometry import box_faces, build_particles
from twinsph.particles import WALL
from twinsph.reference.arrays import SurfaceFrames
from twinsph.reference.boundary import boundary_strength, monaghan_phi
from twinsph.scene import Scene

C0 = 20.0
BETA = 0.02 * C0**2
RHO0 = 1000.0


def phi_formula(q: float) -> float:
    """Phi(q) as printed in docs/theory.md section 6.2."""
    if 0.0 < q <= 2.0 / 3.0:
        return 2.0 / 3.0
    if 2.0 / 3.0 < q <= 1.0:
        return 2.0 * q * (1.0 - 3.0 * q / 4.0)
    if 1.0 < q <= 2.0:
        return 0.5 * (2.0 - q) ** 2
    return 0.0


def test_monaghan_phi_matches_the_piecewise_formula():
    qs = np.concatenate(
        [
            np.linspace(-1.0, 3.0, 4001),
            [0.0, 1e-12, 2.0 / 3.0, np.nextafter(2.0 / 3.0, 1.0), 1.0, np.nextafter(1.0, 2.0)],
            [np.nextafter(2.0, 0.0), 2.0, np.nextafter(2.0, 3.0)],
        ]
    )
    for q in qs:
        assert monaghan_phi(float(q)) == pytest.approx(phi_formula(float(q)), rel=1e-14, abs=1e-15)


def test_monaghan_phi_is_continuous_at_its_knots():
    for knot in (2.0 / 3.0, 1.0, 2.0):
        left = monaghan_phi(knot - 1e-9)
        right = monaghan_phi(knot + 1e-9)
        assert left == pytest.approx(right, abs=1e-8)


def _single_wall_particle(dim):
    normal = np.zeros((1, dim))
    normal[0, 1] = 1.0
    tangent1 = np.zeros((1, dim))
    tangent1[0, 0] = 1.0
    tangent2 = np.zeros((1, dim))
    if dim == 3:
        tangent2[0, 2] = 1.0
    spacing = np.array([[0.02, 0.025]])
    curved = np.zeros(1, np.int8)
    return normal, tangent1, tangent2, spacing, curved


@pytest.mark.parametrize("dim", [2, 3])
def test_boundary_strength_is_zero_on_the_far_side_and_beyond_2h(dim):
    h = 0.03
    frame = _single_wall_particle(dim)
    for y in (-0.5 * h, -1e-12, 0.0, 2.0 * h, 2.0 * h + 1e-12, 3.0 * h):
        rak = np.zeros(dim)
        rak[1] = y
        assert boundary_strength(rak, 0, SurfaceFrames(*frame), h, BETA) == 0.0
    for y in (1e-6 * h, 0.3 * h, h, 1.9 * h, 2.0 * h - 1e-9):
        rak = np.zeros(dim)
        rak[1] = y
        assert boundary_strength(rak, 0, SurfaceFrames(*frame), h, BETA) > 0.0


@pytest.mark.parametrize("dim", [2, 3])
def test_boundary_strength_is_gamma_times_the_hat_weight(dim):
    h = 0.03
    frame = _single_wall_particle(dim)
    dp1, dp2 = frame[3][0]
    rng = np.random.default_rng(5)
    for _ in range(200):
        y = rng.uniform(0.01, 1.99) * h
        x1 = rng.uniform(-1.2, 1.2) * dp1
        x2 = rng.uniform(-1.2, 1.2) * dp2 if dim == 3 else 0.0
        rak = np.array([x1, y, x2][:dim])
        chi = max(0.0, 1.0 - abs(x1) / dp1)
        if dim == 3:
            chi *= max(0.0, 1.0 - abs(x2) / dp2)
        expected = BETA / y * phi_formula(y / h) * chi
        got = boundary_strength(rak, 0, SurfaceFrames(*frame), h, BETA)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12 * BETA / h)


# ------------------------------------------------------------------ a probe along a floor
def _walls_from_box_faces(lo, hi, dx):
    walls = box_faces(lo, hi, dx, inward=True, open_top=True)
    m = np.full(len(walls.x), RHO0 * dx ** len(lo))
    return walls.x, walls.normal, walls.tangent1, walls.tangent2, walls.spacing, walls.curved, m


def _walls_from_scene(lo, hi, dx):
    scene = Scene(len(lo), dx, c0=C0, boundary="repulsive").add_tank(lo, hi)
    particles, _ = build_particles(scene, scene.resolve())
    wall = particles.kind == WALL
    assert wall.all()
    return (
        particles.x,
        particles.normal,
        particles.tangent1,
        particles.tangent2,
        particles.spacing,
        particles.curved,
        particles.m,
    )


def _wall_force(probe, m_a, walls, h):
    """f_a = sum_k m_k/(m_a + m_k) Gamma chi n_k over wall particles within 2h."""
    x, normal, tangent1, tangent2, spacing, curved, m = walls
    frames = SurfaceFrames(normal, tangent1, tangent2, spacing, curved)
    force = np.zeros(len(probe))
    near = np.flatnonzero(np.linalg.norm(probe - x, axis=1) < 2.0 * h)
    for k in near:
        rak = probe - x[k]
        strength = boundary_strength(rak, k, frames, h, BETA)
        force += m[k] / (m_a + m[k]) * strength * normal[k]
    return force


def _assert_constant_normal_force(forces):
    forces = np.asarray(forces)
    normal = forces[:, 1]
    tangential = np.delete(forces, 1, axis=1)
    assert np.all(normal > 0.0)
    assert (normal.max() - normal.min()) / normal.mean() < 0.05
    assert np.abs(tangential).max() < 1e-9 * normal.mean()


@pytest.mark.parametrize("builder", [_walls_from_box_faces, _walls_from_scene])
@pytest.mark.parametrize("height_over_h", [0.5, 1.0])
def test_normal_force_is_constant_sliding_along_a_flat_wall_2d(builder, height_over_h):
    dx = 0.02
    h = 1.5 * dx
    lo, hi = (0.0, 0.0), (1.03, 0.5)  # floor spacing 1.03/52 < dx
    walls = builder(lo, hi, dx)
    floor_spacing = 1.03 / 52
    m_a = RHO0 * dx**2
    y = lo[1] + height_over_h * h
    xs = 0.4 + np.linspace(0.0, 2.5 * floor_spacing, 41)
    forces = [_wall_force(np.array([x, y]), m_a, walls, h) for x in xs]
    _assert_constant_normal_force(forces)


@pytest.mark.parametrize("builder", [_walls_from_box_faces, _walls_from_scene])
@pytest.mark.parametrize("height_over_h", [0.5, 1.0])
@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.37)])
def test_normal_force_is_constant_sliding_along_a_flat_wall_3d(builder, height_over_h, direction):
    dx = 0.02
    h = 1.5 * dx
    lo, hi = (0.0, 0.0, 0.0), (0.53, 0.2, 0.47)  # floor spacings 0.53/27, 0.47/24 < dx
    walls = builder(lo, hi, dx)
    m_a = RHO0 * dx**3
    y = lo[1] + height_over_h * h
    d = np.array([direction[0], 0.0, direction[1]])
    d /= np.linalg.norm(d)
    start = np.array([0.21, y, 0.19])
    path = np.linspace(0.0, 2.5 * dx, 31)
    forces = [_wall_force(start + s * d, m_a, walls, h) for s in path]
    _assert_constant_normal_force(forces)


@pytest.mark.parametrize("length", [1.0, 1.03, 0.777])
def test_hat_weights_of_a_flat_face_sum_to_one_2d(length):
    dx = 0.02
    h = 1.5 * dx
    walls = _walls_from_box_faces((0.0, 0.0), (length, 0.4), dx)
    x, normal, tangent1, tangent2, spacing, curved, _ = walls
    floor = np.flatnonzero(normal[:, 1] == 1.0)
    y = 0.7 * h
    gamma = BETA / y * phi_formula(y / h)
    rng = np.random.default_rng(3)
    for xt in rng.uniform(2.0 * h, length - 2.0 * h, 200):
        probe = np.array([xt, y])
        weights = [
            boundary_strength(probe - x[k], k,
                              SurfaceFrames(normal, tangent1, tangent2, spacing, curved), h, BETA)
            / gamma
            for k in floor
        ]
        assert sum(weights) == pytest.approx(1.0, rel=1e-12)


def test_hat_weights_of_a_flat_face_sum_to_one_3d():
    dx = 0.02
    h = 1.5 * dx
    walls = _walls_from_box_faces((0.0, 0.0, 0.0), (0.41, 0.2, 0.37), dx)
    x, normal, tangent1, tangent2, spacing, curved, _ = walls
    floor = np.flatnonzero(normal[:, 1] == 1.0)
    y = 1.2 * h
    gamma = BETA / y * phi_formula(y / h)
    rng = np.random.default_rng(4)
    for xt, zt in rng.uniform(2.0 * h, 0.37 - 2.0 * h, (100, 2)):
        probe = np.array([xt, y, zt])
        total = sum(
            boundary_strength(probe - x[k], k,
                              SurfaceFrames(normal, tangent1, tangent2, spacing, curved), h, BETA)
            for k in floor
        )
        assert total / gamma == pytest.approx(1.0, rel=1e-12)
