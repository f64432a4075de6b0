"""Short stability stress runs (the long ones: `python -m benchmarks.stress`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsph
from benchmarks import stress
from benchmarks.monitor import (
    boundary_potential,
    internal_energy,
    phi_over_q_integral,
    total_energy,
)
from twinsph import cases
from twinsph.geometry import build_particles


def test_internal_energy_is_the_integral_of_p_over_rho_squared():
    """de/drho = p / rho^2 (docs/theory.md section 2), checked by central differences."""
    for gamma, pb in ((7.0, 0.0), (1.0, 500.0)):
        params = twinsph.Scene(2, 0.01, c0=20.0, gamma=gamma, p_background=pb).resolve()
        rho = np.array([990.0, 1000.0, 1013.0])
        step = 1e-4
        slope = (internal_energy(rho + step, params) - internal_energy(rho - step, params)) / (
            2 * step)
        p = params.B * ((rho / params.rho0) ** gamma - 1.0) + pb
        np.testing.assert_allclose(slope, p / rho**2, rtol=1e-6, atol=1e-9)
        assert internal_energy(np.array([params.rho0]), params)[0] == 0.0


def test_total_energy_of_still_water_is_its_potential_and_internal_energy():
    # the repulsive walls (the poster's) hold a potential; walls that carry pressure none
    scene = cases.get("hydrostatic", dim=2, water_depth=0.2, dx=0.04, boundary="repulsive")
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    fluid = particles.kind == 0
    bulk = np.sum(particles.m[fluid] * (9.81 * particles.x[fluid, 1]
                                        + internal_energy(particles.rho[fluid], params)))
    walls = boundary_potential(particles, params)
    # the first fluid layer starts h from the wall particles, inside the force's range 2h:
    # at least the bottom row's share, (m/2) beta int_1^2 Phi(s)/s ds per particle
    bottom_row = np.isclose(particles.x[fluid, 1], particles.x[fluid, 1].min())
    floor_share = bottom_row.sum() * 0.5 * particles.m[fluid][0] * 0.02 * params.c0**2 \
        * phi_over_q_integral(1.0)
    assert walls >= 0.99 * floor_share > 0
    assert total_energy(particles, params) == pytest.approx(bulk + walls, rel=1e-12)


def test_a_run_that_blows_up_is_a_row_with_its_fault_not_an_error():
    spec = stress.StressSpec("test", "dam-break", "density band 1e-4",
                             stress._dam_break(6, density_band=1e-4), 0.05)
    row = stress.run_stress(spec, "reference")
    assert row.verdict == "blew up"
    assert "density outside the allowed band" in row.fault
    assert row.t_reached < 0.05


def test_short_hydrostatic_run_is_stable_and_loses_nothing():
    spec = stress.StressSpec("test", "hydrostatic", "0.2 s", stress._hydrostatic(0.3, 6), 0.2,
                             probes=((0.3, 0.0),))
    row = stress.run_stress(spec, "reference")
    assert row.verdict == "stable" and row.lost == 0 and row.t_reached >= 0.2
    assert row.max_density_deviation < 0.02
    assert abs(row.energy_drift) < 0.1
    assert row.probes[0] == pytest.approx(1000 * 9.81 * 0.3, rel=0.3)


def test_perturbed_lattice_stays_inside_its_box_and_is_seeded():
    x = np.zeros((50, 2)) + 0.5
    a = stress.perturbed_lattice(x, 0.25, 0.1)
    assert np.all(np.abs(a - x) <= 0.025) and np.array_equal(a, stress.perturbed_lattice(x, 0.25,
                                                                                          0.1))


def test_perturbed_taylor_green_runs_a_few_steps():
    spec = stress.StressSpec("perturbed", "taylor-green", "eps 0.5",
                             stress._perturbed_taylor_green(0.5, 10), 0.02)
    row = stress.run_stress(spec, "reference")
    assert row.verdict == "stable" and row.particles == 100


def test_largest_stable_cfl_stops_at_the_first_unstable_value():
    rows = [stress.StressRow("cfl", "dam-break", f"verlet, CFL {c}", "reference", "float64", 1.0,
                             verdict=v)
            for c, v in ((0.2, "stable"), (0.4, "stable"), (0.6, "blew up"), (0.8, "stable"))]
    assert stress.largest_stable_cfl(rows) == {"verlet": 0.4}


def test_precision_comparison_is_skipped_with_a_reason_on_the_reference():
    (row,) = stress.precision_rows([], [], "reference")
    assert row["verdict"].startswith("skipped") and "float64 only" in row["verdict"]


def test_every_spec_builds_its_scene():
    for spec in stress.specs(quick=True):
        scene = spec.build()
        assert scene.resolve().dx > 0 and math.isfinite(spec.t_end), spec.setting


@pytest.mark.slow  # ~12 s: keeps the README's test command within 5 minutes
def test_stress_command_writes_rows(tmp_path):
    stress.main(["--quick", "--only", "perturbed", "--out", str(tmp_path)])
    (md,) = tmp_path.glob("stress-reference-*.md")
    text = md.read_text()
    assert text.count("| taylor-green |") == 3 and "| hydrostatic |" in text
    assert (md.with_suffix(".json")).stat().st_size > 100


@pytest.mark.slow
def test_dam_break_runs_to_25_sqrt_h_over_g():
    """PySPH's dam_break_2d stopped at t sqrt(g/H) = 2.1; this one runs to 25 (a/10)."""
    (spec,) = [s for s in stress.specs() if s.group == "dam-break-long"]
    row = stress.run_stress(spec, "reference")
    assert row.verdict != "blew up", row.fault
    assert row.t_reached / row.time_scale >= 25


@pytest.mark.gpu
def test_gpu_blow_up_is_a_row_too():
    spec = stress.StressSpec("test", "dam-break", "density band 1e-4",
                             stress._dam_break(6, density_band=1e-4), 0.05)
    row = stress.run_stress(spec, "gpu")
    assert row.verdict == "blew up" and "density outside the allowed band" in row.fault


@pytest.mark.gpu
def test_gpu_short_hydrostatic_run_agrees_with_the_reference():
    spec = stress.StressSpec("test", "hydrostatic", "0.2 s", stress._hydrostatic(0.3, 6), 0.2,
                             probes=((0.3, 0.0),))
    ref = stress.run_stress(spec, "reference")
    gpu = stress.run_stress(spec, "gpu", "float64")
    assert gpu.verdict == "stable" and abs(gpu.steps - ref.steps) <= 1
    assert gpu.energy_drift == pytest.approx(ref.energy_drift, abs=1e-3)
    assert gpu.max_density_deviation == pytest.approx(ref.max_density_deviation, rel=1e-3)
