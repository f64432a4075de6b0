"""boundary='adami': the generalised wall of Adami, Hu & Adams (2012) on the CPU backends:
the walls' pressure extrapolated from the fluid around them, what it refuses, and a tank
that it holds still (the comparison with dynamic boundary particles: docs/decisions.md)."""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.particles import FLUID, WALL

G = 9.81


def _tank(dx=0.05, **params):
    return cases.get("hydrostatic", dim=2, dx=dx, boundary="adami", delta_method="fourtakas",
                     **params)


@pytest.mark.slow  # a 28 s run: with the slow tests, out of the README's 5 minutes
def test_the_floor_s_pressure_continues_the_water_s_hydrostatic_pressure():
    """At the start, with the water at rest in hydrostatic balance, a floor particle's
    extrapolated pressure is rho0 g (H - y) at its own depth, below the water (eq. 27 of
    Adami et al. 2012 with a_w = 0), to a few per cent of rho0 g H."""
    sim = twinsph.Simulation(_tank(), backend="reference")
    particles, _ = sim.backend.state()
    params = sim.params
    fluid, wall = particles.kind == FLUID, particles.kind == WALL
    top = particles.x[fluid, 1].max() + 0.5 * params.dx
    x_lo, x_hi = particles.x[fluid, 0].min(), particles.x[fluid, 0].max()
    nearest = np.min(np.linalg.norm(particles.x[:, None, :] - particles.x[None, fluid, :],
                                    axis=2), axis=1)
    reached = nearest < params.support  # wall particles with fluid inside their support
    under = wall & reached & (particles.x[:, 0] > x_lo + 3 * params.dx) & (
        particles.x[:, 0] < x_hi - 3 * params.dx) & (particles.x[:, 1] < 0.0)
    assert under.sum() > 0
    expected = params.rho0 * G * (top - particles.x[under, 1])
    scale = params.rho0 * G * top
    assert np.max(np.abs(particles.p[under] - expected)) < 0.03 * scale
    # a wall particle with no fluid inside its support keeps the background pressure
    assert (wall & ~reached).sum() > 0
    assert np.all(particles.p[wall & ~reached] == params.p_background)


@pytest.mark.parametrize("integrator", ["verlet", "verlet-dualsphysics",
                                        "predictor-corrector"])
def test_the_parallel_backend_equals_the_reference_with_adami_walls(integrator):
    scene = _tank(dx=0.1, integrator=integrator)
    runs = []
    for backend in ("reference", "parallel"):
        sim = twinsph.Simulation(scene, backend=backend)
        sim.run(1e9, progress=False, max_steps=30)
        runs.append(sim.backend.state()[0])
    for field in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field


@pytest.mark.parametrize("settings,message", [
    ({"density_method": "summation"}, "needs 'continuity'"),
])
def test_what_adami_walls_refuse(settings, message):
    with pytest.raises(ValueError, match=message):
        _tank(**settings).resolve()


def test_a_scene_without_walls_or_bodies_runs_no_wall_stage_whatever_the_boundary():
    """The default boundary applies to walls and bodies; a periodic box has neither, so it
    builds no layers and its plan and first steps are those of any other model."""
    runs = []
    for boundary in ("adami", "repulsive"):
        scene = cases.get("taylor-green", 2, dx=0.1, boundary=boundary)
        assert scene.resolve().boundary == boundary
        sim = twinsph.Simulation(scene, backend="reference")
        plan = sim.plan.describe()
        assert "extrapolated" not in plan and "wall" not in plan, plan
        sim.run(1e9, progress=False, max_steps=5)
        runs.append(sim.backend.state()[0])
    for field in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field


@pytest.mark.slow
def test_a_tank_with_adami_walls_is_still_and_hydrostatic():
    """H = 1 m at H/20 after 2 s: the lower half's pressure within 1% of rho0 g (H - y) on
    average, the largest speed under 0.02 sqrt(gH), no particle lost."""
    sim = twinsph.Simulation(_tank(), backend="parallel")
    sim.run(2.0, progress=False)
    particles, _ = sim.backend.state()
    fluid = particles.kind == FLUID
    assert fluid.sum() == sim.particle_counts["fluid"]
    top = particles.x[fluid, 1].max() + 0.5 * sim.params.dx
    deep = fluid & (particles.x[:, 1] < 0.5 * top)
    expected = sim.params.rho0 * G * (top - particles.x[deep, 1])
    error = np.mean(np.abs(particles.p[deep] - expected)) / (sim.params.rho0 * G * top)
    assert error < 0.01
    assert np.abs(particles.v[fluid]).max() < 0.02 * np.sqrt(G * top)
