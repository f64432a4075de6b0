"""Gauges read known values: hydrostatic pressure at a probe, the height of a column at
rest, the kinetic energy of the Taylor-Green vortex, the force on a body held still."""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.gauges import Gauges, column_height_at, kernel_values, kinetic_energy, pressure_at
from twinsph.geometry import build_particles
from twinsph.reference.kernels import KERNEL_IDS, kernel_norm, kernel_w

G = 9.81


@pytest.mark.parametrize("kernel", ["wendland", "cubic"])
@pytest.mark.parametrize("dim", [2, 3])
def test_gauge_kernel_equals_the_reference_kernel(kernel, dim):
    params = twinsph.Scene(dim, 0.01, kernel=kernel, c0=10.0).resolve()
    r = np.linspace(0.0, 2.2 * params.h, 57)
    kid = KERNEL_IDS[kernel]
    alpha = kernel_norm(kid, dim, params.h)
    expected = [kernel_w(kid, ri / params.h, alpha) for ri in r]
    np.testing.assert_allclose(kernel_values(params, r), expected, rtol=1e-13, atol=0)


def _still_tank(dim=2):
    scene = cases.get("hydrostatic", dim=dim, water_depth=0.4, dx=0.02)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    return particles, params


def test_pressure_probe_reads_hydrostatic_pressure_in_still_water():
    particles, params = _still_tank()
    depth = 0.4
    probes = np.array([(0.4, 0.05), (0.4, 0.2), (0.2, 0.31)])
    expected = 1000 * G * (depth - probes[:, 1])
    measured = pressure_at(probes, particles, params)
    assert np.all(np.abs(measured - expected) < 0.01 * 1000 * G * depth), measured


def test_pressure_probe_outside_the_fluid_is_nan():
    particles, params = _still_tank()
    assert np.isnan(pressure_at([(0.4, 0.55)], particles, params)[0])


def test_column_height_of_water_at_rest_is_its_depth():
    particles, params = _still_tank()
    heights = column_height_at([0.1, 0.4, 0.7], particles, params)
    np.testing.assert_allclose(heights, 0.4, atol=1e-9)


def test_column_height_ignores_a_lone_drop_above_the_surface():
    particles, params = _still_tank()
    drop = np.flatnonzero(particles.kind == 0)[0]
    particles.x[drop] = (0.41, 0.7)
    assert column_height_at([0.41], particles, params)[0] == pytest.approx(0.4, abs=1e-9)


def test_kinetic_energy_of_the_taylor_green_vortex():
    """E = rho0 L^2 U^2 / 4 per metre of depth (docs/theory.md section 9), to the lattice's
    accuracy."""
    scene = cases.get("taylor-green", dim=2)
    particles, _ = build_particles(scene, scene.resolve())
    assert kinetic_energy(particles) == pytest.approx(1000 * 1.0 * 1.0 / 4, rel=1e-9)


def test_a_run_samples_its_gauges_and_writes_them_to_gauges_csv(tmp_path):
    """A short run of the still tank (0.05 s): every sample row is what the gauges read from
    the particles, the first one at t = 0 from the built particles; gauges.csv holds the same
    table under the gauges' column names; the probe starts at the hydrostatic pressure (within
    1% of rho0 g H) and stays in the water, and the column stays at its depth within dx."""
    scene = cases.get("hydrostatic", dim=2, water_depth=0.4, dx=0.02)
    params = scene.resolve()
    gauges = Gauges(pressure_points=[(0.2, 0.1)], height_at=[0.2])
    result = twinsph.simulate(scene, backend="reference", t_end=0.05, progress=False,
                              sample_interval=0.01, gauges=gauges, out=tmp_path)
    names = gauges.columns()
    assert list(result.gauges) == names
    table = np.column_stack([result.gauges[name] for name in names])
    assert table.shape[0] >= 5 and table[0, 0] == 0.0 and table[-1, 0] == result.t
    particles, _ = build_particles(scene, params)
    np.testing.assert_allclose(table[0], gauges.sample(0.0, particles, params, 0), rtol=1e-12)
    written = np.loadtxt(tmp_path / "gauges.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(written, table, rtol=1e-15)
    header = (tmp_path / "gauges.csv").read_text().splitlines()[0]
    assert header == ",".join(names)
    probe = result.gauges["p_0 [Pa]"]  # the probe at (0.2, 0.1)
    assert abs(probe[0] - 1000 * G * 0.3) < 0.01 * 1000 * G * 0.4, probe
    assert np.all(np.isfinite(probe)), probe
    np.testing.assert_allclose(result.gauges["height_0 [m]"], 0.4, atol=0.02)  # at x = 0.2


@pytest.mark.slow
def test_force_on_a_body_held_still_in_still_water_is_its_buoyancy():
    """A fixed disc (R = 0.06 m) under 0.2 m of water: the mean hydrodynamic force over the
    last 0.2 s is upward and within 5% of rho0 g pi R^2 (measured: 3.1% above). The body's
    particles carry the fluid's pressure and the fluid starts dx/2 off its surface, so it
    displaces its own disc (the poster's repulsive bodies held the water about one dx off,
    displacing a disc of about R + dx: 15% was their allowance about that); the gauges run
    and are written to gauges.csv."""
    dx, radius, depth, width = 0.01, 0.06, 0.4, 0.8
    scene = twinsph.Scene(2, dx, damping_time=0.3)
    scene.add_tank((0, 0), (width, 0.6))
    scene.add_fluid_box((0, 0), (width, depth), hydrostatic=True)
    scene.add_body("circle", (width / 2, 0.2), radius, density=1000.0, fixed=True)
    gauges = Gauges(pressure_points=[(width / 4, 0.1)], height_at=[width / 4])
    result = twinsph.simulate(scene, backend="reference", t_end=0.6, progress=False,
                              sample_interval=0.02, gauges=gauges)
    late = result.bodies["t"] > 0.4
    lift = result.bodies["force"][late, 0, 1].mean()
    assert lift == pytest.approx(1000 * G * np.pi * radius**2, rel=0.05)
    assert np.abs(result.bodies["center"] - (width / 2, 0.2)).max() == 0.0  # held still
    assert result.gauges["height_0 [m]"][-1] == pytest.approx(depth, abs=dx)
    probe = result.gauges["p_0 [Pa]"][-1]
    assert probe == pytest.approx(1000 * G * (depth - 0.1), rel=0.05)


def _two_depths_3d(dx=0.02):
    """3D water 0.1 m deep, and 0.2 m deep over z < 0.25 m, on a 1 x 0.5 m floor (particles
    only, no run)."""
    scene = twinsph.Scene(3, dx, c0=20.0)
    scene.add_fluid_box((0.0, 0.0, 0.0), (1.0, 0.1, 0.5))
    scene.add_fluid_box((0.0, 0.1, 0.0), (1.0, 0.2, 0.25))
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    return particles, params


def test_a_3d_column_height_reads_at_an_x_z_point_or_across_the_width_at_an_x():
    """In 3D an (x, z) gauge reads the water at that point, an x alone the highest water
    across the width there."""
    particles, params = _two_depths_3d()
    deep, shallow, across = column_height_at([(0.5, 0.1), (0.5, 0.4), 0.5], particles, params)
    assert deep == pytest.approx(0.2, abs=1e-9)
    assert shallow == pytest.approx(0.1, abs=1e-9)
    assert across == pytest.approx(0.2, abs=1e-9)
    assert Gauges(height_at=[(0.5, 0.1), 0.5]).positions() == {
        "height_0 [m]": {"x": 0.5, "z": 0.1}, "height_1 [m]": {"x": 0.5}}


@pytest.mark.parametrize("gauges,message", [
    (Gauges(height_at=[(0.2, 0.1)]), r"height_at\[0\]=\(0.2, 0.1\) is not valid"),
    (Gauges(height_at=[0.2, float("nan")]), r"height_at\[1\]=nan is not valid"),
    (Gauges(pressure_points=[(0.2, 0.1, 0.0)]), r"pressure_points\[0\]=\(0.2, 0.1, 0.0\)"),
])
def test_gauges_that_cannot_sample_the_scene_are_refused_before_the_run(gauges, message):
    """A 2D run's gauges: an (x, z) height or a 3D probe is refused with its entry named,
    before a step is taken."""
    scene = cases.get("hydrostatic", dim=2, water_depth=0.4, dx=0.04)
    with pytest.raises(ValueError, match=message):
        twinsph.simulate(scene, backend="reference", t_end=0.01, progress=False, gauges=gauges)
