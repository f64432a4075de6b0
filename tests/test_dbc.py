"""boundary='dbc': dynamic boundary particles (Crespo et al. 2007, as in DualSPHysics) on the
reference: the walls' lattice and starting densities, what the first version refuses, and
the walls' densities in a run. The hydrostatic tank that they hold still and the repulsive
walls cannot is in tests/test_physics.py, beside the xfail."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.geometry import build_particles, hydrostatic_density
from twinsph.particles import FLUID, WALL


def _tank(dim=2, dx=0.02, **params):
    scene = cases.get("hydrostatic", dim=dim, water_depth=0.5, dx=dx, boundary="dbc", **params)
    resolved = scene.resolve()
    particles, _ = build_particles(scene, resolved)
    return scene, resolved, particles


@pytest.mark.parametrize("dim,dx", [(2, 0.02), (3, 0.1)])
def test_walls_continue_the_fluid_lattice_a_support_deep_at_the_water_s_density(dim, dx):
    scene, params, particles = _tank(dim, dx)
    dx = params.dx
    fluid, wall = particles.x[particles.kind == FLUID], particles.x[particles.kind == WALL]
    # on the fluid's own lattice: lo + (i + 1/2) dx on every axis
    offsets = (wall - np.asarray(scene.tanks[0].lo)) / dx - 0.5
    assert np.allclose(offsets, np.round(offsets), atol=1e-9)
    layers = math.ceil(params.support / dx - 1e-9)
    assert layers == 3  # h = 1.5 dx: the support is 3 dx
    assert np.isclose(wall[:, 1].min(), scene.tanks[0].lo[1] - (layers - 0.5) * dx)
    # the nearest wall particle of every fluid particle is at least dx away
    gaps = np.min(np.linalg.norm(fluid[:, None, :] - wall[None, :, :], axis=2), axis=1)
    assert gaps.min() >= dx * (1 - 1e-9)
    # no surface frames: dynamic boundary particles push by their pressure
    assert not np.any(particles.normal[particles.kind == WALL])
    # the density of still water at each wall particle's depth below the surface
    top = scene.fluid_boxes[0].hi[1]
    rho = particles.rho[particles.kind == WALL]
    expected = hydrostatic_density(params, np.clip(top - wall[:, 1], 0.0, None))
    assert np.allclose(rho, expected, rtol=1e-12)
    assert rho.min() == params.rho0 and rho.max() > params.rho0


@pytest.mark.parametrize("field,value,case", [
    ("integrator", "predictor-corrector", "dam-break"),
    ("density_method", "summation", "dam-break"),
    ("boundary", "dbc", "dam-break-body"),  # bodies
    ("boundary", "dbc", "taylor-green"),  # no tank walls to build
])
def test_what_the_first_version_cannot_run_is_refused_naming_the_field(field, value, case):
    params = {"boundary": "dbc", field: value}
    with pytest.raises(ValueError, match=field) as raised:
        twinsph.Simulation(cases.get(case, 2, **params), backend="reference")
    assert str(value) in str(raised.value)


def test_the_plan_names_the_wall_pressure_not_the_wall_repulsion():
    scene = cases.get("dam-break", 2, dx=0.146 / 8, boundary="dbc")
    sim = twinsph.Simulation(scene, backend="reference")
    assert sim.plan.dbc and not sim.plan.has_frames
    assert any("dynamic boundary" in t for t in sim.plan.terms["compute_force"])
    assert not any("repulsion" in t for t in sim.plan.terms["compute_force"])


@pytest.mark.slow  # ~20 s: keeps the README's test command within 5 minutes
@pytest.mark.parametrize("integrator", ["verlet", "verlet-dualsphysics"])
def test_dam_break_walls_hold_the_fluid_with_their_pressure(integrator):
    """The column falls on the floor and runs into the far wall: the walls' densities rise
    where the water presses (never below rho0) and no fluid particle gets into a wall."""
    scene = cases.get("dam-break", 2, dx=0.146 / 10, boundary="dbc", integrator=integrator)
    sim = twinsph.Simulation(scene, backend="reference")
    start = sim.backend.state()[0]
    walls = start.kind == WALL
    sim.run(0.6, progress=False)
    end = sim.backend.state()[0]
    assert sim.backend.lost == 0
    assert end.rho[walls].min() >= sim.params.rho0
    # the far wall, hit by the front, is denser than it started
    far = walls & (start.x[:, 0] > scene.tanks[0].hi[0])
    assert end.rho[far].max() > start.rho[far].max()
    assert np.array_equal(end.x[walls], start.x[walls])  # walls do not move
    lo, hi = np.asarray(scene.tanks[0].lo), np.asarray(scene.tanks[0].hi)
    fluid = end.x[end.kind == FLUID]
    assert fluid[:, 0].min() > lo[0] and fluid[:, 0].max() < hi[0]
    assert fluid[:, 1].min() > lo[1]


def test_3d_dam_break_runs_on_dynamic_boundary_particles():
    """3D from the same code: 40 steps of a coarse 3D dam break, walls no lighter than rho0
    and fixed, the fluid inside the tank, nothing lost."""
    scene = cases.get("dam-break", 3, dx=0.146 / 5, boundary="dbc")
    sim = twinsph.Simulation(scene, backend="reference")
    start = sim.backend.state()[0]
    sim.run(1e9, max_steps=40, progress=False)
    end = sim.backend.state()[0]
    walls = end.kind == WALL
    assert sim.steps == 40 and sim.backend.lost == 0
    assert end.rho[walls].min() >= sim.params.rho0
    assert end.rho[walls].max() > sim.params.rho0
    assert np.array_equal(end.x[walls], start.x[walls])
    lo, hi = np.asarray(scene.tanks[0].lo), np.asarray(scene.tanks[0].hi)
    fluid = end.x[end.kind == FLUID]
    assert np.all(fluid > lo) and np.all(fluid[:, [0, 2]] < hi[[0, 2]])
