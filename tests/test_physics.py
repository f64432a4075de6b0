"""Whole runs of the reference against experiment and analytic solutions (issue 2).

Sizes and times are stated per test. The dam break runs in seconds and stays in the default
test command; the other runs take 0.5-4 minutes each on two cores and are marked `slow`.
"""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.experiments import load

G = 9.81


def test_dam_break_front_within_10_percent_of_martin_moyce():
    """n^2 = 2 column (a = 0.146 m, dx = a/15): mean relative error of Z = x/a against the
    Martin & Moyce a = 2.25 in table, at the table's own times T = t sqrt(2g/a), no time
    shift, over the points before the front reaches the far wall (Z < 4). Measured with the
    default walls 7.0% (the poster's repulsive walls 12.5%; docs/decisions.md, "The default
    boundary")."""
    a = 0.146
    scene = cases.get("dam-break", dim=2, dx=a / 15)
    table = load("martin_moyce_1952_n2_2_a2.25in_front_table")
    valid = table["Z"] < 4.0
    t_last = table["T"][valid].max() / np.sqrt(2 * G / a)
    result = twinsph.simulate(scene, backend="reference", t_end=t_last + 0.01, progress=False,
                              sample_interval=0.002)
    time_scaled = result.front["t"] * np.sqrt(2 * G / a)
    front = np.interp(table["T"][valid], time_scaled, result.front["x"] / a)
    error = np.mean(np.abs(front - table["Z"][valid]) / table["Z"][valid])
    assert error <= 0.10, f"mean relative front error {error:.3f}"
    assert result.lost == 0


def _water_entry(body_density: float, t_end: float):
    diameter = 0.11
    scene = cases.get("water-entry", dim=2, dx=diameter / 10, body_density=body_density)
    result = twinsph.simulate(scene, backend="reference", t_end=t_end, progress=False,
                              sample_interval=0.01)
    return result, cases.case_parameters("water-entry", dim=2, dx=diameter / 10,
                                         body_density=body_density)


@pytest.mark.slow
def test_heavy_ball_sinks_and_rests_on_the_floor():
    """body_density 2000 (dx = D/10, 2 s): the ball reaches the floor and stays there, its
    lowest point within 2h of the floor over the last half second, never through the wall
    layer (the wall particles sit one dx below the floor)."""
    result, p = _water_entry(2000.0, 2.0)
    radius = p["diameter"] / 2
    lowest = result.bodies["center"][:, 0, 1] - radius
    h = result.params.h
    late = result.bodies["t"] >= result.t - 0.5
    assert lowest[late].max() <= 2 * h, f"lowest point up to {lowest[late].max():.4f} m"
    assert lowest.min() > -p["dx"], f"through the wall layer: {lowest.min():.4f} m"


@pytest.mark.slow
def test_light_ball_comes_back_up_and_floats():
    """body_density 300 (dx = D/10, 1 s): the ball's centre stays above the still water level
    over the last half of the run (Archimedes: 0.16 D above) and it never leaves the tank."""
    result, p = _water_entry(300.0, 1.0)
    centre = result.bodies["center"][:, 0, :]
    late = result.bodies["t"] >= 0.5 * result.t
    assert centre[late, 1].min() > p["water_depth"], f"centre down to {centre[late, 1].min()}"
    radius = p["diameter"] / 2
    assert centre[:, 0].min() - radius > 0 and centre[:, 0].max() + radius < p["tank_width"]
    assert centre[:, 1].min() - radius > -p["dx"]


@pytest.mark.slow
def test_taylor_green_decay_rate_within_10_percent():
    """50 x 50, Re = 100: the decay rate of max|u| fitted over 0.1 <= t <= 1 s is within 10%
    of the analytic 8 pi^2 / Re (docs/theory.md section 9)."""
    scene = cases.get("taylor-green", dim=2)
    sim = twinsph.Simulation(scene, backend="reference")
    times, speeds = [], []
    while sim.t < 1.0:
        sim.run(sim.t + 0.02, progress=False)
        times.append(sim.t)
        particles, _ = sim.backend.state()
        speeds.append(np.abs(particles.v).max())
    times, speeds = np.asarray(times), np.asarray(speeds)
    fit = times >= 0.1
    rate = -np.polyfit(times[fit], np.log(speeds[fit]), 1)[0]
    analytic = 8 * np.pi**2 / 100.0
    assert abs(rate / analytic - 1) <= 0.10, f"decay rate {rate:.4f}, analytic {analytic:.4f}"


def _hydrostatic_tank_at_2s(**scheme):
    """Issue 2's tank, H = 0.5 m, dx = H/25, run 2 s on the reference: the pressure error of
    each horizontal layer more than 3h from the side walls (over rho0 g H, against
    rho0 g (H - y)), the particles lost and the largest speed over sqrt(g H)."""
    depth = 0.5
    params = {"water_depth": depth, "dx": depth / 25, **scheme}
    scene = cases.get("hydrostatic", dim=2, **params)
    p = cases.case_parameters("hydrostatic", dim=2, **params)
    result = twinsph.simulate(scene, backend="reference", t_end=2.0, progress=False)
    fluid = result.kind == 0
    x, pressure = result.x[fluid], result.p[fluid]
    h, dx = result.params.h, p["dx"]
    inner = (x[:, 0] > 3 * h) & (x[:, 0] < p["tank_width"] - 3 * h)
    errors = []
    for layer in range(int(round(depth / dx))):
        sel = inner & (x[:, 1] >= layer * dx) & (x[:, 1] < (layer + 1) * dx)
        if sel.any():
            y = x[sel, 1].mean()
            errors.append(abs(pressure[sel].mean() - 1000 * G * (depth - y)) / (1000 * G * depth))
    speed = np.linalg.norm(result.v[fluid], axis=1).max()
    return errors, result.lost, speed / np.sqrt(G * depth)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "Monaghan (2005) repulsive walls with continuity density: the pressure gradient next to "
    "a wall is cut by the kernel and the wall force is normal only, so the wall force carries "
    "part of the weight of the layers within 2h of the floor (bottom layer pressure 8% of "
    "rho0 g H low at 2 s; the layers above within 4.2%) and a circulation runs along the side "
    "walls (max speed 0.089 sqrt(gH) at 2 s, decaying). Measured 2026-12-13. The same test "
    "passes with boundary='dbc' (below)."))
def test_hydrostatic_tank_pressure_and_stillness():
    """H = 0.5 m, dx = H/25, t = 2 s: pressure averaged in layers more than 3h from the side
    walls within 5% of rho0 g H of rho0 g (H - y) at every depth; no particle lost; the
    largest speed below 2% of sqrt(g H). The poster's repulsive walls, asked for by name."""
    errors, lost, speed = _hydrostatic_tank_at_2s(boundary="repulsive")
    assert lost == 0
    assert max(errors) <= 0.05, f"layer pressure error {max(errors):.3f}"
    assert speed <= 0.02, f"max speed {speed:.4f} sqrt(gH)"


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["verlet", "verlet-dualsphysics"])
def test_hydrostatic_tank_with_dynamic_boundary_particles_is_still_and_hydrostatic(integrator):
    """The test above with dynamic boundary particles (boundary='dbc', Crespo et al. 2007)
    and the diffusion less its hydrostatic part: walls that carry pressure and fill the
    kernel hold the tank still, under either Verlet (measured: layers within 1.15%, largest
    speed 0.0070 sqrt(gH) with both; docs/decisions.md, *Dynamic boundary particles*)."""
    errors, lost, speed = _hydrostatic_tank_at_2s(boundary="dbc", delta_method="fourtakas",
                                                  integrator=integrator)
    assert lost == 0
    assert max(errors) <= 0.05, f"layer pressure error {max(errors):.3f}"
    assert speed <= 0.02, f"max speed {speed:.4f} sqrt(gH)"
