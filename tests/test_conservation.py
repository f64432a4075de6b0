"""Conservation and reproducibility of the reference solver in a closed periodic box."""

from __future__ import annotations

import numpy as np

import twinsph
from twinsph.scene import Scene

DX = 0.05
N_SIDE = 20
L = N_SIDE * DX
C0 = 10.0
RHO0 = 1000.0


def periodic_box(seed=0, speed=0.5, jitter=0.0, **params) -> Scene:
    """A fully periodic 2D box of fluid on a (jittered) lattice with random velocities.

    No gravity and no walls; a positive background pressure keeps the pressure positive so
    the random flow does not clump (tensile instability)."""
    rng = np.random.default_rng(seed)
    axis = (np.arange(N_SIDE) + 0.5) * DX
    x = np.stack([g.ravel() for g in np.meshgrid(axis, axis, indexing="ij")], axis=1)
    x += jitter * DX * rng.uniform(-1.0, 1.0, x.shape)
    v = speed * rng.standard_normal(x.shape)
    settings = dict(
        c0=C0,
        gravity=(0.0, 0.0),
        periodic=(0, 1),
        domain=((0.0, 0.0), (L, L)),
        p_background=0.05 * RHO0 * C0**2,
    )
    settings.update(params)
    return Scene(2, DX, **settings).add_fluid_particles(x, v)


def _momentum(particles) -> np.ndarray:
    return np.sum(particles.m[:, None] * particles.v, axis=0)


def _internal_energy(rho, params) -> np.ndarray:
    """e(rho) with de/drho = p/rho^2 for the Tait law p = B[(rho/rho0)^g - 1] + p_b, e(rho0)=0."""
    B, g, rho0, pb = params.B, params.gamma, params.rho0, params.p_background
    if g == 1.0:
        return B / rho0 * np.log(rho / rho0) + (B - pb) * (1.0 / rho - 1.0 / rho0)
    return B / (rho0 * (g - 1.0)) * ((rho / rho0) ** (g - 1.0) - 1.0) + (B - pb) * (
        1.0 / rho - 1.0 / rho0
    )


def _total_energy(sim) -> float:
    pt = sim.backend.particles
    kinetic = 0.5 * np.sum(pt.m * np.sum(pt.v * pt.v, axis=1))
    return kinetic + float(np.sum(pt.m * _internal_energy(pt.rho, sim.params)))


def _kinetic_energy(sim) -> float:
    pt = sim.backend.particles
    return 0.5 * float(np.sum(pt.m * np.sum(pt.v * pt.v, axis=1)))


def test_total_momentum_is_conserved_in_a_periodic_box():
    sim = twinsph.Simulation(periodic_box(seed=1), backend="reference")
    pt = sim.backend.particles
    start = _momentum(pt)
    scale = pt.n * pt.m.max() * np.abs(pt.v).max()
    x0 = pt.x.copy()
    sim.run(1e6, progress=False, max_steps=200)
    assert sim.steps == 200
    assert np.abs(start).max() > 1e-3 * scale  # a net momentum to keep (nothing subtracted)
    assert np.abs(_momentum(pt) - start).max() <= 1e-12 * scale
    # the flow really moved, and particles crossed the periodic faces (wrapped back in)
    moved = np.abs(pt.x - x0)
    assert np.count_nonzero((moved > 0.5 * DX) & (moved < 0.5 * L)) > 10
    assert np.count_nonzero(moved > 0.5 * L) > 0


def test_pressure_work_balances_internal_energy_rate_semi_discretely():
    # alpha = delta = 0, gamma = 1: p = c0^2 (rho - rho0) + p_b. With e' = p/rho^2,
    # d/dt [sum 1/2 m v^2 + sum m e(rho)] = sum m v.a + sum m p/rho^2 drho/dt = 0 exactly
    # for the symmetric pressure form and the continuity equation (Monaghan 1992).
    for seed in range(3):
        sim = twinsph.Simulation(
            periodic_box(seed=seed, jitter=0.2, alpha=0.0, delta=0.0, gamma=1.0),
            backend="reference",
        )
        backend = sim.backend
        pt = backend.particles
        rng = np.random.default_rng(50 + seed)
        pt.rho[:] = RHO0 * (1.0 + 0.01 * rng.uniform(-1.0, 1.0, pt.n))
        backend.build_table()
        backend.compute_density_pressure()
        backend.compute_force()
        np.testing.assert_allclose(
            pt.p, C0**2 * (pt.rho - RHO0) + sim.params.p_background, rtol=1e-12
        )
        work = np.sum(pt.m * np.sum(pt.v * backend.acc, axis=1))
        heating = np.sum(pt.m * pt.p / pt.rho**2 * backend.drho)
        assert abs(work) > 1.0  # both sides are far from zero
        assert abs(work + heating) <= 1e-10 * abs(work)


def _energy_error(cfl: float, t_end: float) -> float:
    sim = twinsph.Simulation(
        periodic_box(seed=2, alpha=0.0, delta=0.0, cfl=cfl), backend="reference"
    )
    start = _total_energy(sim)
    kinetic = _kinetic_energy(sim)
    sim.run(t_end, progress=False)
    return abs(_total_energy(sim) - start) / kinetic


def test_velocity_verlet_energy_error_is_second_order_in_the_time_step():
    # energy error at a fixed simulated time (c0 t = 13 h, about 100 steps at CFL 0.2) for
    # CFL 0.4, 0.2, 0.1, 0.05: each halving of the step cuts it by about 4
    t_end = 0.1
    errors = np.array([_energy_error(cfl, t_end) for cfl in (0.4, 0.2, 0.1, 0.05)])
    assert errors[-1] > 1e-8  # well above round-off
    assert np.all(errors[:-1] / errors[1:] > 3.0)


def _dam_break_run():
    scene = Scene(2, 0.02)
    scene.add_tank((0.0, 0.0), (1.0, 0.6))
    scene.add_fluid_box((0.0, 0.0), (0.4, 0.4), hydrostatic=True)
    sim = twinsph.Simulation(scene, backend="reference")
    x0 = sim.backend.particles.x.copy()
    sim.run(1e6, progress=False, max_steps=100)
    particles, _ = sim.backend.state()
    return sim, particles, x0


def test_two_runs_of_the_same_scene_give_identical_arrays():
    first, a, x0 = _dam_break_run()
    second, b, _ = _dam_break_run()
    assert first.steps == second.steps == 100
    assert first.t == second.t
    assert first.dt == second.dt
    for name in ("x", "v", "rho", "p", "kind"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.abs(a.x - x0).max() > 1e-4  # the fluid moved: the comparison is not vacuous
