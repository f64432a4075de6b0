"""Bodies that carry the fluid's pressure (boundary='adami', Adami, Hu & Adams 2012) on the
CPU backends: how they are built, the pair forces between them and the fluid, their
extrapolated pressure, contact with the floor, and floating."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsph
from twinsph.geometry import body_gap, body_layers, build_particles, count_particles
from twinsph.parameters import contact_resting_gap
from twinsph.particles import BODY, FLUID, WALL
from twinsph.scene import Scene

G = 9.81
DX = 0.02


def _tank(body_shape="rectangle", size=(0.2, 0.1), centre=(0.5, 0.45), density=500.0,
          dx=DX, depth=0.4, **params):
    """A tank 1 m wide with `depth` of still water and one body."""
    scene = Scene(2, dx, boundary="adami", delta_method="fourtakas", **params)
    scene.add_tank((0.0, 0.0), (1.0, 1.0))
    scene.add_fluid_box((0.0, 0.0), (1.0, depth), hydrostatic=True)
    scene.add_body(body_shape, centre, size, density=density)
    return scene


@pytest.mark.parametrize("shape,size,dim", [("rectangle", (0.2, 0.1), 2), ("circle", 0.1, 2),
                                            ("box", (0.2, 0.1, 0.12), 3), ("sphere", 0.1, 3)])
def test_a_body_is_a_support_deep_with_its_outer_particles_half_a_spacing_inside(shape, size,
                                                                                dim):
    support = 2.6 * DX
    points, volumes = body_layers(shape, size if isinstance(size, tuple) else (size,), DX,
                                  support)
    if shape in ("circle", "sphere"):
        inside_by = size - np.linalg.norm(points, axis=1)
        solid = math.pi * size**2 if dim == 2 else 4.0 / 3.0 * math.pi * size**3
        thickest_shell = solid - (math.pi * (size - 3 * DX) ** 2 if dim == 2
                                  else 4.0 / 3.0 * math.pi * (size - 3 * DX) ** 3)
        assert volumes.sum() == pytest.approx(thickest_shell, rel=1e-12)
    else:
        inside_by = np.min(0.5 * np.asarray(size) - np.abs(points), axis=1)
        assert volumes == pytest.approx(np.full(len(points), DX**dim), rel=1e-9)
    assert inside_by.min() == pytest.approx(0.5 * DX, abs=1e-12)  # the outer layer
    assert inside_by.max() < support  # no deeper than the support ...
    assert inside_by.max() > support - DX  # ... and all of it
    # spacing ~dx: no two particles closer than 0.6 dx
    gaps = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() > 0.6 * DX


@pytest.mark.parametrize("shape,size", [("rectangle", (0.2, 0.1)), ("circle", 0.07)])
def test_the_fluid_starts_half_a_spacing_off_the_body_and_the_counts_are_exact(shape, size):
    # the box's faces on the faces of the fluid lattice's cells (x = 0.4, y = 0.16)
    scene = _tank(shape, size, centre=(0.5, 0.21))
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    assert body_gap(params) == 0.5 * DX
    fluid = particles.x[particles.kind == FLUID] - (0.5, 0.21)
    if shape == "circle":
        off = np.linalg.norm(fluid, axis=1) - size
    else:
        off = np.max(np.abs(fluid) - 0.5 * np.asarray(size), axis=1)
    assert off.min() >= 0.5 * DX - 1e-12
    assert off.min() < DX  # and no wider a void ...
    if shape == "rectangle":  # ... on any face: a full row half a spacing off each face
        for axis, half in ((0, 0.1), (1, 0.05)):
            row = np.abs(np.abs(fluid[:, axis]) - (half + 0.5 * DX)) < 1e-9
            across = np.abs(fluid[row, 1 - axis]) < (0.05, 0.1)[axis]
            assert across.sum() == 2 * round((0.1, 0.2)[axis] / DX), axis
    body = particles.kind == BODY
    assert np.all(particles.m[body] > 0.0)
    counts = count_particles(scene, params)
    assert counts == {"fluid": int((particles.kind == FLUID).sum()),
                      "wall": int((particles.kind == WALL).sum()), "body": int(body.sum())}


@pytest.mark.slow  # ~16 s: with the slow tests, out of the README's 5 minutes
def test_the_pair_forces_between_fluid_and_body_cancel():
    """Without gravity or walls, the fluid's pressure and viscous forces on the body
    particles are minus the body's on the fluid, pair by pair: the total momentum rate is
    zero to round-off."""
    scene = Scene(2, DX, boundary="adami", c0=20.0, gravity=(0.0, 0.0), nu=1e-4, alpha=0.05)
    scene.add_fluid_box((0.0, 0.0), (0.6, 0.6))
    scene.add_body("circle", (0.3, 0.3), 0.1, density=700.0)
    sim = twinsph.Simulation(scene, backend="reference")
    backend = sim.backend
    pt = backend.particles
    rng = np.random.default_rng(7)
    fluid, body = pt.kind == FLUID, pt.kind == BODY
    pt.rho[fluid] *= 1.0 + 0.01 * rng.standard_normal(fluid.sum())
    pt.v[fluid] = 0.05 * rng.standard_normal((fluid.sum(), 2))
    backend.build_table()
    backend.compute_density_pressure(0.0)
    assert np.ptp(pt.p[body]) > 0.0  # the body particles carry pressure
    backend.compute_force()
    momentum_rate = (pt.m[:, None] * backend.acc)[fluid | body].sum(axis=0)
    scale = np.abs(pt.m[fluid, None] * backend.acc[fluid]).sum()
    assert np.all(np.abs(momentum_rate) < 1e-12 * scale)
    assert np.abs(backend.acc[body]).max() > 0.0


def test_a_fixed_body_s_particles_carry_the_hydrostatic_pressure():
    """At rest, a fixed body deep in still water: its particles' extrapolated pressure is
    rho0 g (H - y) to a few per cent of rho0 g H (eq. 27 of Adami et al. 2012, a_w = 0)."""
    scene = Scene(2, DX, boundary="adami", delta_method="fourtakas")
    scene.add_tank((0.0, 0.0), (1.0, 1.0))
    scene.add_fluid_box((0.0, 0.0), (1.0, 0.6), hydrostatic=True)
    scene.add_body("rectangle", (0.5, 0.3), (0.2, 0.2), density=2000.0, fixed=True)
    sim = twinsph.Simulation(scene, backend="reference")
    pt = sim.backend.particles
    body = pt.kind == BODY
    outer = body & (np.max(np.abs(pt.x - (0.5, 0.3)) - 0.1, axis=1) > -DX)
    expected = 1000.0 * G * (0.6 - pt.x[outer, 1])
    assert np.max(np.abs(pt.p[outer] - expected)) < 0.03 * 1000.0 * G * 0.6


@pytest.mark.parametrize("integrator", ["verlet", "predictor-corrector"])
def test_the_parallel_backend_equals_the_reference_with_bodies_that_carry_pressure(integrator):
    scene = _tank(dx=0.04, integrator=integrator)
    scene.add_body("circle", (0.2, 0.3), 0.06, density=1500.0)
    runs = []
    for backend in ("reference", "parallel"):
        sim = twinsph.Simulation(scene, backend=backend)
        sim.run(1e9, progress=False, max_steps=40)
        runs.append(sim.backend.state())
    for field in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(runs[0][0], field), getattr(runs[1][0], field)), field
    for field in ("center", "velocity", "angle", "force", "contact_force"):
        assert np.array_equal(getattr(runs[0][1], field), getattr(runs[1][1], field)), field


def test_a_body_placed_at_the_resting_gap_has_one_layer_of_fluid_under_it():
    scene = _tank(size=(0.2, 0.1), centre=(0.5, 0.05 + DX), density=800.0)
    params = scene.resolve()
    assert contact_resting_gap(params) == pytest.approx(DX)
    particles, _ = build_particles(scene, params)
    fluid = particles.x[particles.kind == FLUID]
    under = fluid[(np.abs(fluid[:, 0] - 0.5) < 0.1) & (fluid[:, 1] < DX)]
    assert len(under) == round(0.2 / DX)  # the whole bottom
    assert under[:, 1] == pytest.approx(np.full(len(under), 0.5 * DX))


def test_a_wall_s_particles_press_on_a_body_with_the_pressure_they_carry():
    """A fixed block on one layer of still water (hydrostatic start): the floor's particles
    under it carry the layer's pressure, and the body's loads count it, so the water's force
    on the block is its buoyancy to 5%. The fluid's pairs alone give 38% of it (the body's
    support under its bottom is mostly floor), less than the weight of a block of density
    800, which then stayed on the floor."""
    scene = Scene(2, DX, boundary="adami", delta_method="fourtakas")
    scene.add_tank((0.0, 0.0), (1.0, 1.0))
    scene.add_fluid_box((0.0, 0.0), (1.0, 0.4), hydrostatic=True)
    scene.add_body("rectangle", (0.5, 0.05 + DX), (0.2, 0.1), density=800.0, fixed=True)
    backend = twinsph.Simulation(scene, backend="reference").backend
    backend.build_table()
    backend.compute_density_pressure(0.0)
    backend.compute_force()
    pt = backend.particles
    floor_under = (pt.kind == WALL) & (np.abs(pt.x[:, 0] - 0.5) < 0.1) & (pt.x[:, 1] < 0.0) \
        & (pt.x[:, 1] > -DX)
    assert pt.p[floor_under] == pytest.approx(np.full(floor_under.sum(), 1000.0 * G * 0.41),
                                              rel=0.02)
    force = backend.bodies_state().force[0]
    assert force[1] == pytest.approx(1000.0 * G * 0.2 * 0.1, rel=0.05)
    assert abs(force[0]) < 1e-9 * force[1]


@pytest.mark.slow
def test_a_block_lighter_than_water_placed_on_the_floor_rises_to_the_surface():
    """Density 800, placed on the floor at the resting gap (one layer of water under it):
    the water's pressure on its bottom lifts it (slowly at first: the water must flow in
    under it as the gap opens), and at 2.5 s its centre is near the height at which it
    floats (0.386 m), from 0.075 m."""
    dx = 0.025
    scene = _tank(size=(0.2, 0.1), centre=(0.5, 0.05 + dx), density=800.0, dx=dx)
    sim = twinsph.Simulation(scene, backend="parallel")
    sim.run(2.5, progress=False)
    assert sim.backend.bodies_state().center[0, 1] > 0.35


@pytest.mark.slow
def test_a_dense_body_dropped_into_the_tank_comes_to_rest_on_the_floor():
    """Density 2000, dropped from above the water: it sinks and comes to rest on the floor,
    no body particle below the floor's face and the gap between the body's bottom and the
    face within dx of the contact springs' resting gap (dx)."""
    dx = 0.025
    scene = _tank(size=(0.1, 0.1), centre=(0.5, 0.3), density=2000.0, dx=dx)
    sim = twinsph.Simulation(scene, backend="parallel")
    sim.run(1.0, progress=False)
    pt, bodies = sim.backend.state()
    assert abs(bodies.velocity[0, 1]) < 0.02
    bottom = bodies.center[0, 1] - 0.05
    assert abs(bottom - contact_resting_gap(scene.resolve())) < dx
    assert pt.x[pt.kind == BODY, 1].min() > 0.0


@pytest.mark.slow
def test_a_floating_box_settles_at_the_archimedes_height_upright():
    """A 0.2 x 0.1 m box of density 500 released with its bottom at the still level of
    0.4 m of water: over the last second of 3 s its centre is within 0.5 dx of the height
    Archimedes gives (with the level's rise), and it stays upright."""
    scene = _tank()
    sim = twinsph.Simulation(scene, backend="parallel")
    draught = 0.5 * 0.1
    target = 0.4 + 0.2 * draught / 1.0 - draught + 0.05
    heights, rolls = [], []
    while sim.t < 3.0 - 1e-9:
        sim.run(min(sim.t + 0.05, 3.0), progress=False)
        bodies = sim.backend.bodies_state()
        rolls.append(abs(math.degrees(bodies.angle[0])))
        if sim.t > 2.0 + 1e-9:
            heights.append(bodies.center[0, 1])
    assert abs(np.mean(heights) - target) < 0.5 * DX
    assert max(rolls) < 2.0
