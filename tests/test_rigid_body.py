"""Rigid-body dynamics alone (no fluid, no walls, no gravity): free rotation (docs/theory.md
section 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsph
from twinsph.particles import BODY
from twinsph.reference.body import rotation_matrix
from twinsph.scene import Scene

STEPS = 1000


def _angular_momentum_and_energy(bodies, b=0):
    """Lab-frame L = Q I_body omega_body and T = 1/2 omega . I omega of body b."""
    inertia = bodies.inertia[b]
    omega = bodies.omega[b]
    rotation = rotation_matrix(bodies.quaternion[b])
    return rotation @ (inertia * omega), 0.5 * float(np.sum(inertia * omega * omega))


@pytest.fixture(scope="module")
def tumbling_box():
    """A 0.3 x 0.2 x 0.1 m box (density 1000) spun about a tilt of its intermediate axis y,
    sampled every step: (body-frame omega, lab L, energy) histories and the simulation."""
    dx = 0.02
    # dt = cfl h / c0 = 0.2 x 0.03 / 2 = 3 ms: 1000 steps span 3 s, about one flip of the
    # intermediate axis for a spin of 10 rad/s with a 0.5 % perturbation
    scene = Scene(
        3, dx, gravity=(0.0, 0.0, 0.0), c0=2.0, domain=((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    )
    scene.add_body(
        "box", (0.0, 0.0, 0.0), (0.3, 0.2, 0.1), density=1000.0, angular_velocity=(0.05, 10.0, 0.05)
    )
    sim = twinsph.Simulation(scene, backend="reference")
    bodies = sim.backend.bodies
    omegas, momenta, energies = [], [], []

    def sample():
        momentum, energy = _angular_momentum_and_energy(bodies)
        omegas.append(bodies.omega[0].copy())
        momenta.append(momentum)
        energies.append(energy)

    sample()
    for _ in range(STEPS // 50):
        sim.run(1e6, progress=False, max_steps=50)
        sample()
    return sim, np.array(omegas), np.array(momenta), np.array(energies)


def test_box_inertia_is_that_of_the_solid_box(tumbling_box):
    sim, *_ = tumbling_box
    bodies = sim.backend.bodies
    mass = 1000.0 * 0.3 * 0.2 * 0.1
    assert bodies.mass[0] == pytest.approx(mass, rel=1e-12)
    expected = mass / 12.0 * np.array([0.2**2 + 0.1**2, 0.3**2 + 0.1**2, 0.3**2 + 0.2**2])
    np.testing.assert_allclose(bodies.inertia[0], expected, rtol=1e-12)


def test_free_box_runs_1000_steps_and_tumbles_about_its_intermediate_axis(tumbling_box):
    sim, omegas, _, _ = tumbling_box
    assert sim.steps == STEPS
    wy = omegas[:, 1]
    assert wy[0] == pytest.approx(10.0)
    # the spin about y changes sign (or at least falls below half) during the run
    assert np.any(wy < 0.0) or wy.min() < 0.5 * wy[0]


def test_free_box_keeps_its_lab_frame_angular_momentum_vector(tumbling_box):
    _, _, momenta, _ = tumbling_box
    drift = np.linalg.norm(momenta - momenta[0], axis=1).max()
    assert drift <= 1e-6 * np.linalg.norm(momenta[0])


def test_free_box_keeps_its_kinetic_energy(tumbling_box):
    _, _, _, energies = tumbling_box
    assert np.abs(energies - energies[0]).max() <= 1e-6 * energies[0]


def test_free_box_quaternion_stays_a_unit_quaternion(tumbling_box):
    sim, *_ = tumbling_box
    assert np.linalg.norm(sim.backend.bodies.quaternion[0]) == pytest.approx(1.0, abs=1e-12)


def test_free_box_particles_move_rigidly_with_the_body(tumbling_box):
    sim, *_ = tumbling_box
    particles, bodies = sim.backend.particles, sim.backend.bodies
    body = particles.kind == BODY
    rotation = rotation_matrix(bodies.quaternion[0])
    expected = bodies.center[0] + bodies.offset[body] @ rotation.T
    np.testing.assert_allclose(particles.x[body], expected, rtol=0, atol=1e-12)
    # and the body is really turned away from its start
    assert np.abs(rotation - np.eye(3)).max() > 0.1


def test_free_rectangle_2d_keeps_its_angular_velocity_and_shape():
    dx = 0.01
    omega = 3.0
    scene = Scene(2, dx, gravity=(0.0, 0.0), c0=1.0, domain=((-0.4, -0.4), (0.4, 0.4)))
    scene.add_body("rectangle", (0.05, -0.02), (0.2, 0.1), density=500.0, angular_velocity=(omega,))
    sim = twinsph.Simulation(scene, backend="reference")
    particles, bodies = sim.backend.particles, sim.backend.bodies
    body = particles.kind == BODY
    centre0 = bodies.center[0].copy()
    distance0 = np.linalg.norm(particles.x[body] - centre0, axis=1)
    sim.run(1e6, progress=False, max_steps=300)
    assert sim.steps == 300
    assert bodies.omega[0, 2] == omega
    np.testing.assert_array_equal(bodies.center[0], centre0)
    distance = np.linalg.norm(particles.x[body] - bodies.center[0], axis=1)
    np.testing.assert_allclose(distance, distance0, rtol=0, atol=1e-12)
    # it really turned: by omega t (more than a quarter turn here)
    assert bodies.angle[0] == pytest.approx(omega * sim.t, rel=1e-12)
    assert bodies.angle[0] > 0.5 * math.pi
    c, s = math.cos(bodies.angle[0]), math.sin(bodies.angle[0])
    turned = bodies.offset[body] @ np.array([[c, s], [-s, c]])
    np.testing.assert_allclose(particles.x[body], bodies.center[0] + turned, atol=1e-12)
