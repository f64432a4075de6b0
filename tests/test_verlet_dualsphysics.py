"""integrator='verlet-dualsphysics': DualSPHysics's three-level Verlet with one neighbour pass
per step (reference/advect.py), on the reference: the update formulas, the Euler step every
VERLET_EULER_EVERY steps, what it refuses, momentum, restart and the dam break beside the
default integrator, and delta_lagged, which keeps the step's odd-even mode from growing."""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.checkpoint import write_checkpoint
from twinsph.scene import VERLET_EULER_EVERY


def test_steps_follow_the_three_level_formulas_with_euler_steps_between():
    """From the saved x^n, v^n, v^{n-1}, rho^n, rho^{n-1} and the rates of x^n, each step
    gives x^{n+1} = x^n + dt v^n + dt^2/2 a^n and v^{n+1} = v^{n-1} + 2 dt a^n
    (rho likewise), except steps 0, 40, 80, ...: v^{n+1} = v^n + dt a^n."""
    scene = cases.get("dam-break", 2, dx=0.0146, integrator="verlet-dualsphysics")
    sim = twinsph.Simulation(scene, backend="reference")
    be = sim.backend
    fluid = be.particles.kind == 0
    checked = {"euler": 0, "verlet": 0}
    v_previous = rho_previous = None
    while sim.steps < VERLET_EULER_EVERY + 3:
        x, v, rho = be.particles.x.copy(), be.particles.v.copy(), be.particles.rho.copy()
        acc, drho, dt = be.acc.copy(), be.drho.copy(), sim.dt
        euler = sim.steps % VERLET_EULER_EVERY == 0
        sim.run(1e9, max_steps=1, progress=False)
        new = be.particles
        np.testing.assert_allclose(new.x[fluid], (x + dt * v + 0.5 * dt * dt * acc)[fluid],
                                   rtol=0, atol=1e-15)
        if euler:
            v_expected, rho_expected = v + dt * acc, rho + dt * drho
        else:
            v_expected = v_previous + 2 * dt * acc
            rho_expected = rho_previous + 2 * dt * drho
        np.testing.assert_allclose(new.v[fluid], v_expected[fluid], rtol=0, atol=1e-13)
        np.testing.assert_allclose(new.rho[fluid], rho_expected[fluid], rtol=1e-15, atol=0)
        checked["euler" if euler else "verlet"] += 1
        v_previous, rho_previous = v, rho
    assert checked == {"euler": 2, "verlet": VERLET_EULER_EVERY + 1}


def test_plan_runs_one_neighbour_pass_and_records_its_stage_time():
    scene = cases.get("dam-break", 2, dx=0.0292, integrator="verlet-dualsphysics")
    result = twinsph.simulate(scene, backend="reference", t_end=0.01, progress=False)
    assert result.plan.stages == ("build_table", "compute_rates", "advect")
    assert "one neighbour pass: density by continuity" in result.plan.terms["compute_rates"]
    assert result.stage_times["compute_rates"] > 0
    assert result.stage_times["compute_density_pressure"] == 0.0
    assert result.stage_times["compute_force"] == 0.0


@pytest.mark.parametrize("field,value,case,extra", [
    ("density_method", "summation", "dam-break", {}),
    ("shifting", True, "taylor-green", {}),
    ("integrator", "verlet-dualsphysics", "water-entry", {}),
])
def test_what_it_cannot_run_is_refused_naming_the_field(field, value, case, extra):
    params = {"integrator": "verlet-dualsphysics", field: value, **extra}
    with pytest.raises(ValueError, match=field) as raised:
        twinsph.Simulation(cases.get(case, 2, **params), backend="reference")
    assert str(value) in str(raised.value)


def test_closed_periodic_box_conserves_momentum():
    """Random velocities in a periodic box, no gravity: the total momentum after 200 steps
    equals the initial to 1e-12 of N m max|v| (as the default integrator, issue 2)."""
    rng = np.random.default_rng(3)
    dx, n_side = 0.05, 12
    side = dx * n_side
    scene = twinsph.Scene(2, dx, gravity=(0.0, 0.0), c0=20.0, periodic=(0, 1),
                          domain=((0.0, 0.0), (side, side)), integrator="verlet-dualsphysics")
    grid = (np.stack(np.meshgrid(np.arange(n_side), np.arange(n_side)), -1).reshape(-1, 2)
            + 0.5) * dx
    velocities = rng.normal(0.0, 0.5, grid.shape)
    scene.add_fluid_particles(grid, velocities)
    sim = twinsph.Simulation(scene, backend="reference")
    pt = sim.backend.particles
    before = (pt.m[:, None] * pt.v).sum(axis=0)
    scale = pt.n * pt.m.max() * np.abs(pt.v).max()
    sim.run(1e9, max_steps=200, progress=False)
    after = (pt.m[:, None] * pt.v).sum(axis=0)
    assert np.abs(after - before).max() <= 1e-12 * scale


@pytest.mark.parametrize("boundary", ["repulsive", "dbc"])
def test_restart_mid_cycle_ends_bit_identical(tmp_path, boundary):
    """A checkpoint taken between two Euler steps carries v^{n-1} and rho^{n-1} (with
    dynamic boundary particles the walls' too): the restarted run ends where the
    uninterrupted one does, to the bit."""
    scene = cases.get("dam-break", 2, dx=0.0146, integrator="verlet-dualsphysics",
                      boundary=boundary)
    whole = twinsph.Simulation(scene, backend="reference")
    whole.run(1e9, progress=False, max_steps=90)
    first = twinsph.Simulation(scene, backend="reference")
    first.run(1e9, progress=False, max_steps=53)
    second = twinsph.Simulation.from_checkpoint(write_checkpoint(tmp_path / "c.npz", first))
    second.run(1e9, progress=False, max_steps=37)
    a, b = whole.backend.state()[0], second.backend.state()[0]
    for name in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (whole.t, whole.steps) == (second.t, second.steps)


def test_dam_break_front_follows_the_default_integrator():
    """The surge front at t = 0.25 s (dx = a/10) within 2 dx of velocity Verlet's: the same
    physics through another integrator."""
    fronts = {}
    for integrator in ("verlet", "verlet-dualsphysics"):
        scene = cases.get("dam-break", 2, dx=0.0146, integrator=integrator)
        sim = twinsph.Simulation(scene, backend="reference")
        sim.run(0.25, progress=False)
        fronts[integrator] = sim.backend.front_position()
    assert abs(fronts["verlet"] - fronts["verlet-dualsphysics"]) <= 2 * 0.0146, fronts


@pytest.mark.parametrize("case,dim,dx,extra", [
    ("dam-break", 2, 0.0146, {}),
    ("dam-break", 3, 0.0292, {}),
    ("hydrostatic", 2, 0.05, {"delta_method": "fourtakas"}),
    ("dam-break", 2, 0.0146, {"boundary": "dbc"}),
    ("dam-break", 3, 0.0292, {"boundary": "dbc"}),
], ids=["dam-break-2d", "dam-break-3d", "hydrostatic-2d", "dam-break-2d-dbc",
        "dam-break-3d-dbc"])
def test_one_pass_rates_equal_the_two_stages_to_the_bit(case, dim, dx, extra):
    """compute_rates (the force walk also summing the continuity rate and counting the fluid
    neighbours) gives what compute_density_pressure then compute_force give, bit for bit:
    the same pairs in the same order, the pair term written once (add_continuity_pair).
    With dynamic boundary particles the walls' rates and pressures too."""
    params = {"integrator": "verlet-dualsphysics", **extra}
    sim = twinsph.Simulation(cases.get(case, dim, dx=dx, **params), backend="reference")
    sim.run(1e9, max_steps=30, progress=False)
    be = sim.backend
    be.build_table()
    be.compute_rates()
    one_pass = {**be.derivatives(), "p": be.particles.p.copy(),
                "count": be.fluid_neighbour_counts()}
    be.drho[...] = np.nan
    be.n_fluid_neighbours[...] = -1
    be.compute_density_pressure(0.0)
    be.compute_force()
    two_stages = {**be.derivatives(), "p": be.particles.p.copy(),
                  "count": be.fluid_neighbour_counts()}
    fluid = be.particles.kind == 0
    for name in ("drho", "acc", "visc_max", "p", "count"):
        assert np.array_equal(one_pass[name][fluid], two_stages[name][fluid]), name
    if extra.get("boundary") == "dbc":
        walls = be.particles.kind == 1
        assert np.abs(one_pass["drho"][walls]).max() > 0
        for name in ("drho", "p"):
            assert np.array_equal(one_pass[name][walls], two_stages[name][walls]), name


def _odd_even_amplitudes(delta_lagged: bool, steps: int = 39) -> np.ndarray:
    """max_a |rho_a^n - (rho_a^{n-1} + rho_a^{n+1})/2| of a still periodic box (no gravity,
    no viscosity) after a 0.1% density bump on one particle, step by step from the first
    (Euler) step to the next Euler step."""
    side, dx = 0.2, 0.01
    scene = twinsph.Scene(2, dx, c0=10.0, gravity=(0.0, 0.0), alpha=0.0, periodic=(0, 1),
                          domain=((0.0, 0.0), (side, side)), integrator="verlet-dualsphysics",
                          delta_lagged=delta_lagged)
    count = int(round(side / dx))
    lattice = (np.arange(count) + 0.5) * dx
    gx, gy = np.meshgrid(lattice, lattice, indexing="ij")
    x = np.stack([gx.ravel(), gy.ravel()], axis=1)
    scene.add_fluid_particles(x, np.zeros_like(x))
    sim = twinsph.Simulation(scene, backend="reference")
    sim.backend.particles.rho[len(x) // 2 + count // 2] *= 1.001
    rho = []
    for _ in range(steps):
        sim.run(1e9, max_steps=1, progress=False)
        rho.append(sim.backend.state()[0].rho)
    rho = np.array(rho)
    return np.abs(rho[1:-1] - 0.5 * (rho[:-2] + rho[2:])).max(axis=1)


def test_lagged_diffusion_damps_the_odd_even_mode_that_the_diffusion_feeds():
    """The density diffusion is a damping term: in v^{n+1} = v^{n-1} + 2 dt F^n it makes the
    alternation between odd and even steps grow from one Euler step to the next (the
    float32 one-pass dam break stopped on it, docs/decisions.md, *The one-pass float32 fault
    and delta_lagged*); taken from rho^{n-1}
    (delta_lagged) it makes it decay."""
    fed = _odd_even_amplitudes(False)
    damped = _odd_even_amplitudes(True)
    assert fed[-1] > 10 * fed[0]  # ~50x over the 37 steps
    assert damped[-1] < 0.5 * damped[0]
    assert damped[-1] < 0.01 * fed[-1]


@pytest.mark.parametrize("integrator", ["verlet", "predictor-corrector"])
def test_delta_lagged_is_refused_without_previous_densities(integrator):
    with pytest.raises(ValueError, match="delta_lagged") as raised:
        twinsph.Simulation(cases.get("dam-break", 2, integrator=integrator, delta_lagged=True),
                           backend="reference")
    assert integrator in str(raised.value)
    with pytest.raises(ValueError, match="delta_lagged='yes'"):
        cases.get("dam-break", 2, integrator="verlet-dualsphysics", delta_lagged="yes")


def test_delta_lagged_is_in_the_plan_and_changes_only_the_diffusion():
    """With delta = 0 there is no diffusion to lag: the runs agree to the bit; with it, the
    plan names the term and the run differs."""
    runs = {}
    for lagged in (False, True):
        for delta in (0.0, 0.1):
            scene = cases.get("dam-break", 2, dx=0.0146, integrator="verlet-dualsphysics",
                              delta=delta, delta_lagged=lagged)
            sim = twinsph.Simulation(scene, backend="reference")
            sim.run(1e9, max_steps=60, progress=False)
            runs[lagged, delta] = sim
    assert np.array_equal(runs[False, 0.0].backend.state()[0].x,
                          runs[True, 0.0].backend.state()[0].x)
    assert not np.array_equal(runs[False, 0.1].backend.state()[0].x,
                              runs[True, 0.1].backend.state()[0].x)
    terms = runs[True, 0.1].plan.terms["compute_rates"]
    assert any("delta_lagged" in term for term in terms), terms
