"""The GPU backend mirrors the reference stage by stage, runs the same steps, and is
deterministic. Every test needs CuPy and a CUDA device (marked `gpu`; skipped elsewhere).

Scenes come from `twinsph.cases` at coarse spacings (a few thousand particles at most), so
that the serial reference stays quick.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

pytest.importorskip("cupy")

from twinsph import Simulation, cases  # noqa: E402
from twinsph.backends import gpu_available  # noqa: E402
from twinsph.faults import NOT_FINITE  # noqa: E402
from twinsph.particles import FLUID, LOST, WALL  # noqa: E402

_OK, _DETAIL = gpu_available()
pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not _OK, reason=f"needs a CUDA device: {_DETAIL}"),
]

#: Float64 stage results agree with the reference to this, relative in the max norm
#: (max|gpu - ref| / max|ref|): the kernels repeat the reference's operations in its
#: order, with --fmad=false; only pow (Tait), exp, sin and cos may differ by an ulp.
STAGE_RTOL = 1e-12
#: Per-body force and torque: the device sums in a fixed tree instead of index order.
BODY_RTOL = 1e-10
#: Positions after 200 whole steps, relative to the domain size.
RUN_RTOL = 1e-8


def relative_max_error(gpu, ref) -> float:
    gpu, ref = np.asarray(gpu, float), np.asarray(ref, float)
    scale = np.abs(ref).max()
    return float(np.abs(gpu - ref).max() / (scale if scale > 0 else 1.0))


def gpu_backend_from(sim: Simulation, precision: str = "float64"):
    """A GpuBackend started from the reference simulation's current state."""
    from twinsph.gpu.backend import GpuBackend

    particles, bodies = sim.backend.state()
    return GpuBackend(particles, bodies, sim.params, sim.plan, sim.domain, precision)


def run_reference_until(sim: Simulation, reached, chunk: int = 25, max_steps: int = 4000):
    while not reached(sim):
        if sim.steps >= max_steps:
            raise AssertionError(f"the condition was not reached in {max_steps} steps")
        sim.run(1e9, max_steps=chunk, progress=False)


def compare_stages(sim: Simulation) -> dict[str, float]:
    """Build, density, force and body sums on both backends from the same state; returns
    the relative errors."""
    ref = sim.backend
    gpu = gpu_backend_from(sim)
    errors = {}
    ref.build_table()
    gpu.build_table()
    ref_pairs = {tuple(p) for p in ref.neighbour_pairs().tolist()}
    gpu_pairs = {tuple(p) for p in gpu.neighbour_pairs().tolist()}
    assert gpu_pairs == ref_pairs, (
        f"{len(gpu_pairs ^ ref_pairs)} pairs differ of {len(ref_pairs)}")
    ref.compute_density_pressure(0.0)
    gpu.compute_density_pressure(0.0)
    ref.compute_force()
    gpu.compute_force()
    ref_state, _ = ref.state()
    gpu_state, _ = gpu.state()
    ref_rates, gpu_rates = ref.derivatives(), gpu.derivatives()
    if sim.plan.no_slip:  # the walls' and bodies' no-slip velocities (wall_pressure)
        boundary = ref_state.kind != FLUID
        errors["v_visc"] = relative_max_error(
            gpu.particles.to_scene_order("v_visc")[boundary], ref.v_visc[boundary])
        assert errors["v_visc"] <= STAGE_RTOL, ("v_visc", errors["v_visc"])
    errors["rho"] = relative_max_error(gpu_state.rho, ref_state.rho)
    errors["p"] = relative_max_error(gpu_state.p, ref_state.p)
    errors["drho"] = relative_max_error(gpu_rates["drho"], ref_rates["drho"])
    errors["acc"] = relative_max_error(gpu_rates["acc"], ref_rates["acc"])
    errors["contact_acc"] = relative_max_error(gpu_rates["contact_acc"], ref_rates["contact_acc"])
    errors["visc_max"] = relative_max_error(gpu_rates["visc_max"], ref_rates["visc_max"])
    assert np.array_equal(gpu.fluid_neighbour_counts(), ref.fluid_neighbour_counts())
    if sim.plan.has_bodies:
        ref.move_body("forces_only", 0.0)
        gpu.move_body("forces_only", 0.0)
        ref_bodies, gpu_bodies = ref.bodies_state(), gpu.bodies_state()
        errors["force"] = relative_max_error(gpu_bodies.force, ref_bodies.force)
        errors["torque"] = relative_max_error(gpu_bodies.torque, ref_bodies.torque)
    print("stage errors:", {k: f"{v:.2e}" for k, v in errors.items()})
    for name in ("rho", "p", "drho", "acc", "contact_acc", "visc_max"):
        assert errors[name] <= STAGE_RTOL, (name, errors[name])
    for name in ("force", "torque"):
        if name in errors:
            assert errors[name] <= BODY_RTOL, (name, errors[name])
    return errors


# ----------------------------------------------------------------- stage by stage, float64


def test_hydrostatic_density_diffusion_stages_match_reference():
    """delta_method='fourtakas' (the diffusion less its hydrostatic part), stage by stage
    from a tank that has settled for 100 steps."""
    sim = Simulation(cases.get("hydrostatic", 2, dx=0.025, delta_method="fourtakas"),
                     backend="reference")
    sim.run(1e9, max_steps=100, progress=False)
    errors = compare_stages(sim)
    assert errors["drho"] <= STAGE_RTOL
@pytest.mark.parametrize("boundary", ["repulsive", "dbc"])
@pytest.mark.parametrize("dim", [2, 3])
def test_one_pass_rates_match_reference(dim, boundary):
    """integrator 'verlet-dualsphysics': compute_rates (on the GPU the force kernel compiled
    with ONE_PASS, which also sums the continuity rate) gives the reference's pressure,
    density rate, neighbour counts and acceleration, from a dam break 60 steps in (with
    dynamic boundary particles, the walls' pressures and rates too)."""
    dx = 0.0146 if dim == 2 else 0.0292
    sim = Simulation(cases.get("dam-break", dim, dx=dx, integrator="verlet-dualsphysics",
                               boundary=boundary), backend="reference")
    sim.run(1e9, max_steps=60, progress=False)
    ref = sim.backend
    gpu = gpu_backend_from(sim)
    for backend in (ref, gpu):
        backend.build_table()
        backend.compute_rates()
    ref_rates, gpu_rates = ref.derivatives(), gpu.derivatives()
    errors = {name: relative_max_error(gpu_rates[name], ref_rates[name])
              for name in ("drho", "acc", "visc_max")}
    errors["p"] = relative_max_error(gpu.state()[0].p, ref.state()[0].p)
    print("one-pass errors:", {k: f"{v:.2e}" for k, v in errors.items()})
    assert np.array_equal(gpu.fluid_neighbour_counts(), ref.fluid_neighbour_counts())
    for name, error in errors.items():
        assert error <= STAGE_RTOL, (name, error)


def test_stages_match_reference_where_dam_break_wave_pushes_box_2d():
    """2D: once the dam-break wave reaches the box resting on the floor downstream
    (hydrodynamic force above 1% of its weight, a torque well above rounding), every stage
    agrees with the reference from the same state."""
    scene = cases.get("dam-break-body", 2)
    sim = Simulation(scene, backend="reference")
    bodies = sim.backend.bodies
    weight = bodies.mass[0] * np.linalg.norm(sim.params.gravity)
    half_height = 0.5 * scene.bodies[0].size[1]

    def wave_pushes_box(s):
        force = np.linalg.norm(s.backend.bodies.force[0])
        torque = abs(s.backend.bodies.torque[0, 2])
        return force > 0.01 * weight and torque > 1e-4 * force * half_height

    assert not wave_pushes_box(sim)  # the box starts clear of the water
    run_reference_until(sim, wave_pushes_box)
    compare_stages(sim)
    assert wave_pushes_box(sim)


def test_stages_match_reference_when_sphere_is_half_in_water_3d():
    """3D: a sphere entering still water, half in (centre at the still-water level). At this
    coarse spacing a half-buoyant ball is stopped short by the impact, so it is made dense
    enough (2000 kg/m^3) to go on sinking."""
    depth = 0.15
    scene = cases.get("water-entry", 3, dx=0.022, tank_width=0.4, depth_z=0.3,
                      water_depth=depth, body_density=2000.0)
    sim = Simulation(scene, backend="reference")
    weight = sim.backend.bodies.mass[0] * np.linalg.norm(sim.params.gravity)
    run_reference_until(sim, lambda s: s.backend.bodies.center[0, 1] <= depth, chunk=5)
    compare_stages(sim)
    assert np.linalg.norm(sim.backend.bodies.force[0]) > 0.01 * weight


def test_stages_match_reference_with_two_bodies_of_different_particle_masses():
    """Two bodies of different density: their particles differ in mass, so the kernels read
    each particle's own (a mass array, UNIFORM_MASS off) and the body sums each member's.
    The repulsive bodies: the bodies that carry pressure give each particle a fluid
    particle's mass whatever the body's density."""
    from twinsph import Scene

    scene = Scene(dim=2, dx=0.02, boundary="repulsive")
    scene.add_fluid_box((0.0, 0.0), (1.0, 0.4))
    scene.add_tank((0.0, 0.0), (1.0, 0.6))
    scene.add_body("rectangle", (0.3, 0.3), (0.12, 0.08), density=500.0)
    scene.add_body("rectangle", (0.7, 0.3), (0.12, 0.08), density=1800.0)
    sim = Simulation(scene, backend="reference")
    sim.run(1e9, max_steps=30, progress=False)
    assert gpu_backend_from(sim).kind_masses is None
    errors = compare_stages(sim)
    assert errors["force"] <= BODY_RTOL


def test_walls_amid_the_fluid_in_scene_order_keep_their_frames():
    """Where the walls are not one run of scene indices (a fluid particle moved amid them),
    the frame rows come from the gathered frame_id (FRAME_BY_ID off): the rates equal
    those of the same particles in the scenes' own order (to rounding: within a cell the
    sums run in another order). The repulsive walls: the layered walls have no frames."""
    from dataclasses import fields

    from twinsph.gpu.backend import GpuBackend

    sim = Simulation(cases.get("dam-break", 2, dx=0.0146, boundary="repulsive"),
                     backend="reference")
    sim.run(1e9, max_steps=60, progress=False)
    particles, bodies = sim.backend.state()
    first_wall = int(np.flatnonzero(particles.kind != 0)[0])
    order = np.arange(particles.n)
    order[[first_wall - 1, first_wall + 5]] = order[[first_wall + 5, first_wall - 1]]
    moved = type(particles)(**{f.name: getattr(particles, f.name)[order]
                               for f in fields(particles)})
    rates = []
    for state in (particles, moved):
        gpu = GpuBackend(state, bodies, sim.params, sim.plan, sim.domain, "float64")
        assert gpu.particles.has("frame_id") == (state is moved)
        gpu.build_table()
        gpu.compute_density_pressure(0.0)
        gpu.compute_force()
        rates.append(gpu.derivatives())
    inverse = np.argsort(order)
    for name in ("drho", "acc", "visc_max"):
        error = relative_max_error(rates[1][name][inverse], rates[0][name])
        assert error <= STAGE_RTOL, (name, error)


def test_periodic_stages_match_reference_taylor_green_2d():
    """Minimum image and wrapped cells: the periodic vortex after a few steps."""
    sim = Simulation(cases.get("taylor-green", 2, dx=0.04), backend="reference")
    sim.run(1e9, max_steps=10, progress=False)
    compare_stages(sim)


#: wall_slip 'no-slip' (NO_SLIP), with artificial viscosity alone and with both viscosities
NO_SLIP_SETTINGS = [{}, {"wall_slip": "no-slip"},
                    {"wall_slip": "no-slip", "nu": 1e-4, "alpha": 0.02}]
NO_SLIP_IDS = ["wall-velocity", "no-slip", "no-slip-laminar"]


@pytest.mark.parametrize("slip", NO_SLIP_SETTINGS, ids=NO_SLIP_IDS)
@pytest.mark.parametrize("dim", [2, 3])
def test_adami_wall_stages_match_reference(dim, slip):
    """boundary='adami', stage by stage once the column has reached the far wall: the walls'
    pressures and densities extrapolated from the fluid's (rho, p of every particle are
    compared) and the fluid's pressure pairs with them; with no-slip, the walls' no-slip
    velocities and the viscous terms that read them."""
    dx = 0.0146 if dim == 2 else 0.0292
    sim = Simulation(cases.get("dam-break", dim, dx=dx, boundary="adami",
                               delta_method="fourtakas", **slip), backend="reference")
    run_reference_until(sim, lambda s: s.t >= 0.25)
    walls = sim.backend.state()[0].kind == WALL
    assert (sim.backend.state()[0].p[walls] > sim.params.p_background).any()
    compare_stages(sim)


@pytest.mark.parametrize("slip", NO_SLIP_SETTINGS, ids=NO_SLIP_IDS)
@pytest.mark.parametrize("dim", [2, 3])
def test_stages_match_reference_with_bodies_that_carry_pressure(dim, slip):
    """boundary='adami' with bodies: once the dam-break wave presses on the box standing on
    the floor, the box particles' extrapolated pressures (with its acceleration), the fluid's
    pairs with them, their reaction, the contact springs and the summed force and torque."""
    size = {} if dim == 2 else {"body_size": (0.1168, 0.1168)}  # 4 dx across in 3D
    # twice water's density: the box presses on the contact springs as the wave pushes it
    scene = cases.get("dam-break-body", dim, dx=0.0146 if dim == 2 else 0.0292,
                      boundary="adami", delta_method="fourtakas", body_density=2000.0, **size,
                      **slip)
    sim = Simulation(scene, backend="reference")
    weight = sim.backend.bodies.mass[0] * np.linalg.norm(sim.params.gravity)
    # the wave's first push, while the box still rests on the springs (later the water
    # runs under it and lifts it off)
    run_reference_until(sim, lambda s: np.linalg.norm(s.backend.bodies.force[0])
                        > 0.05 * weight)
    errors = compare_stages(sim)
    if not slip:  # with no-slip the box is off the floor at this moment: no spring to check
        assert np.abs(sim.backend.contact_acc).max() > 0.0  # the box stands on the floor
    assert errors["force"] <= BODY_RTOL


@pytest.mark.parametrize("dim", [2, 3])
def test_dynamic_boundary_stages_match_reference(dim):
    """boundary='dbc', stage by stage once the column has reached the far wall: the walls'
    densities and pressures (rho, p of every particle are compared), their continuity rates
    and the fluid's pressure pairs with them."""
    dx = 0.0146 if dim == 2 else 0.0292
    sim = Simulation(cases.get("dam-break", dim, dx=dx, boundary="dbc"), backend="reference")
    run_reference_until(sim, lambda s: s.t >= 0.25)
    walls = sim.backend.state()[0].kind == WALL
    assert (sim.backend.state()[0].rho[walls] > sim.params.rho0).any()
    errors = compare_stages(sim)
    assert errors["drho"] <= STAGE_RTOL


#: Scenes on cells of 2h/n (cells_per_support n > 1): every stage that walks the stencil.
SMALL_CELL_STAGES = [
    ("dam-break", 2, {"dx": 0.0146, "integrator": "verlet-dualsphysics"}, 60),
    ("dam-break", 3, {"dx": 0.0292, "boundary": "dbc"}, 40),
    ("dam-break-body", 2, {"dx": 0.0073, "body_position_x": 0.2}, 40),
    ("taylor-green", 2, {"dx": 0.04}, 10),
]


@pytest.mark.parametrize("cells_per_support", [2, 3])
@pytest.mark.parametrize("name,dim,params,steps", SMALL_CELL_STAGES,
                         ids=[f"{n}-{d}d" for n, d, _, _ in SMALL_CELL_STAGES])
def test_stages_on_cells_smaller_than_the_support_match_reference(name, dim, params, steps,
                                                                   cells_per_support):
    """cells_per_support 2 and 3 (REACH, a (2n + 1)^d stencil walked in rows): the same
    pairs, the same neighbour counts, the stage results of the reference on the same grid
    (one-pass rates, dynamic walls, a body's force and torque, periodic wrap)."""
    sim = Simulation(cases.get(name, dim, **params, cells_per_support=cells_per_support),
                     backend="reference")
    sim.run(1e9, max_steps=steps, progress=False)
    assert sim.backend.grid.cell_size.min() < sim.params.support
    if sim.plan.one_pass:
        ref = sim.backend
        gpu = gpu_backend_from(sim)
        for backend in (ref, gpu):
            backend.build_table()
            backend.compute_rates()
        assert np.array_equal(gpu.fluid_neighbour_counts(), ref.fluid_neighbour_counts())
        ref_rates, gpu_rates = ref.derivatives(), gpu.derivatives()
        for field in ("drho", "acc", "visc_max"):
            error = relative_max_error(gpu_rates[field], ref_rates[field])
            assert error <= STAGE_RTOL, (field, error)
    else:
        compare_stages(sim)


# ----------------------------------------------------------------- whole runs, float64
WHOLE_RUNS = [
    ("dam-break", 2, {"dx": 0.0146}),
    ("dam-break-body", 2, {"dx": 0.0073, "body_position_x": 0.2}),
    ("water-entry", 2, {"dx": 0.011}),
    ("hydrostatic", 2, {"dx": 0.025}),
    ("taylor-green", 2, {"dx": 0.04}),
    ("dam-break", 3, {"dx": 0.0292}),
    ("dam-break-body", 3, {"dx": 0.0292, "body_size": (0.12, 0.12)}),
    ("water-entry", 3, {"dx": 0.022, "tank_width": 0.4, "depth_z": 0.3, "water_depth": 0.15}),
    ("hydrostatic", 3, {"dx": 0.1}),
    ("taylor-green", 3, {"dx": 2 * np.pi / 12}),
    # periodic wrap at the half step of the predictor-corrector (the move check spans it)
    ("taylor-green", 2, {"dx": 0.04, "integrator": "predictor-corrector"}),
    # the one-pass force kernel (ONE_PASS) and the three-level Verlet with its Euler steps
    ("dam-break", 2, {"dx": 0.0146, "integrator": "verlet-dualsphysics"}),
    ("dam-break", 3, {"dx": 0.0292, "integrator": "verlet-dualsphysics"}),
    ("hydrostatic", 2, {"dx": 0.025, "integrator": "verlet-dualsphysics",
                        "delta_method": "fourtakas", "damping_time": 0.05}),
    # the diffusion from rho^{n-1} (DELTA_LAGGED)
    ("dam-break", 3, {"dx": 0.0292, "integrator": "verlet-dualsphysics",
                      "delta_lagged": True}),
    # dynamic boundary particles (USE_DBC): the walls' densities, pressures and pairs
    ("dam-break", 2, {"dx": 0.0146, "boundary": "dbc"}),
    ("dam-break", 3, {"dx": 0.0292, "boundary": "dbc"}),
    ("hydrostatic", 2, {"dx": 0.025, "boundary": "dbc", "delta_method": "fourtakas"}),
    ("dam-break", 2, {"dx": 0.0146, "boundary": "dbc", "integrator": "verlet-dualsphysics"}),
    ("dam-break", 3, {"dx": 0.0292, "boundary": "dbc", "integrator": "verlet-dualsphysics"}),
    # the generalised wall (ADAMI) and bodies that carry pressure (PRESSURE_BODIES)
    ("dam-break", 2, {"dx": 0.0146, "boundary": "adami"}),
    ("dam-break", 3, {"dx": 0.0292, "boundary": "adami", "integrator": "verlet-dualsphysics"}),
    ("dam-break-body", 2, {"dx": 0.0146, "boundary": "adami"}),
    ("dam-break-body", 2, {"dx": 0.0146, "boundary": "adami",
                           "integrator": "predictor-corrector"}),
    # the walls' and bodies' no-slip velocities (NO_SLIP), with the one-pass kernel too
    ("dam-break-body", 2, {"dx": 0.0146, "boundary": "adami", "wall_slip": "no-slip",
                           "nu": 1e-4, "alpha": 0.02}),
    ("dam-break", 2, {"dx": 0.0146, "boundary": "adami", "wall_slip": "no-slip",
                      "integrator": "verlet-dualsphysics"}),
    # cells of h (cells_per_support 2, DualSPHysics's cells): REACH 2 in every stage
    ("dam-break", 3, {"dx": 0.0292, "integrator": "verlet-dualsphysics", "cells_per_support": 2}),
    ("taylor-green", 2, {"dx": 0.04, "cells_per_support": 2}),
]
_INTEGRATOR_IDS = {"predictor-corrector": "-pc", "verlet-dualsphysics": "-vd"}


@pytest.mark.parametrize("name,dim,params", WHOLE_RUNS,
                         ids=[f"{n}-{d}d" + _INTEGRATOR_IDS.get(p.get("integrator"), "")
                              + ("-lagged" if p.get("delta_lagged") else "")
                              + (f"-{p['boundary']}" if "boundary" in p else "")
                              + ("-no-slip" if p.get("wall_slip") == "no-slip" else "")
                              + (f"-cells{p['cells_per_support']}"
                                 if "cells_per_support" in p else "")
                              for n, d, p in WHOLE_RUNS])
def test_whole_run_positions_match_reference_float64(name, dim, params):
    """200 steps on both backends: the same number of steps and positions within 1e-8 of
    the domain size (the driver reads the GPU clock only every read_interval steps)."""
    scene = cases.get(name, dim, **params)
    ref = Simulation(scene, backend="reference")
    gpu = Simulation(scene, backend="gpu", precision="float64")
    for sim in (ref, gpu):
        sim.run(1e9, max_steps=200, progress=False)
    assert gpu.steps == ref.steps == 200
    lo, hi = ref.domain
    size = float(np.max(np.asarray(hi) - np.asarray(lo)))
    x_ref, x_gpu = ref.backend.state()[0].x, gpu.backend.state()[0].x
    error = float(np.abs(x_gpu - x_ref).max()) / size
    print(f"{name} {dim}D: N={ref.particle_counts['total']} max|dx|/L = {error:.2e}, "
          f"t = {gpu.t:.6g} s (reference {ref.t:.6g} s)")
    assert error <= RUN_RTOL
    assert gpu.t == pytest.approx(ref.t, rel=1e-10)


def test_dropped_particles_match_reference_float64():
    """on_leave='drop': a fluid particle flung out of the domain is marked LOST and counted,
    on both backends alike."""
    scene = cases.get("hydrostatic", 2, dx=0.025, on_leave="drop")
    top = scene.fluid_boxes[0].hi[1]
    scene.add_fluid_particles([[0.5, top + 0.1]], [[0.0, 60.0]])
    ref = Simulation(scene, backend="reference")
    gpu = Simulation(scene, backend="gpu", precision="float64")
    for sim in (ref, gpu):
        sim.run(1e9, max_steps=150, progress=False)
    assert ref.backend.lost == 1
    assert gpu.backend.lost == ref.backend.lost
    kind_ref, kind_gpu = ref.backend.state()[0].kind, gpu.backend.state()[0].kind
    assert np.array_equal(kind_gpu, kind_ref)
    assert np.count_nonzero(kind_gpu == LOST) == 1


# ----------------------------------------------------------------- float32
def _run_pair(name, dim, params, t_end):
    out = {}
    for precision in ("float64", "float32"):
        sim = Simulation(cases.get(name, dim, **params), backend="gpu", precision=precision)
        sim.run(t_end, progress=False)
        out[precision] = sim
    return out["float64"], out["float32"]


def test_float32_front_position_matches_float64():
    """Dam-break surge front at t = 0.1 s (~1150 steps) within dx/20 of float64.

    Float32 rounds positions to ~6e-8 of the tank (~4e-8 m, 5e-6 dx) and densities to
    6e-8 rho0. SPH particle motion amplifies such perturbations (chaotically, near the
    free surface), but the front, the largest x of the held fluid, moves with the bulk of
    the surge: a shift of a twentieth of a spacing would already be a real error (the front
    runs about 2 dx per 0.01 s there). Measured on an H100: 1.5e-5 dx.
    """
    dx = 0.0073
    f64, f32 = _run_pair("dam-break", 2, {"dx": dx}, 0.1)
    front64, front32 = f64.backend.front_position(), f32.backend.front_position()
    print(f"front float64 {front64:.6f} m, float32 {front32:.6f} m, diff/dx = "
          f"{abs(front32 - front64) / dx:.3g}")
    assert abs(front32 - front64) < 0.05 * dx


@pytest.mark.parametrize("delta_method,mean_bound", [("molteni", 1e-4), ("fourtakas", 4e-3)])
def test_float32_hydrostatic_pressure_matches_float64(delta_method, mean_bound):
    """Still water after 0.3 s: the mean pressure of the bottom layer within `mean_bound`
    rho0 g H of float64, and no particle's pressure off by more than 5e-3 rho0 g H.

    The Tait law amplifies density rounding by gamma rho0 c0^2 / (gamma rho0 g H) =
    c0^2 / (g H) = 200 in relative pressure: float32's 6e-8 in rho gives ~1e-5 rho0 g H per
    evaluation, and the continuity integration accumulates it as a random walk over
    ~1700 steps (~5e-4 at worst); the mean over a layer averages the acoustic noise.
    Measured on an H100 with Molteni's diffusion: 4.4e-7 (mean), 1.3e-4 (max). With
    Fourtakas's (the default), which leaves water at rest almost undiffused, the float32
    bottom layer stays 1.6e-3 rho0 g H (7.8 Pa) below float64's (max 2.05e-3; H100,
    2026-12-22): a bias, not noise, whose cause is not yet found (docs/steps/10-accuracy.md,
    known limits); the bound is 2.5x it.
    """
    f64, f32 = _run_pair("hydrostatic", 2, {"dx": 0.025, "delta_method": delta_method}, 0.3)
    params = f64.params
    depth = 0.5
    scale = params.rho0 * np.linalg.norm(params.gravity) * depth
    s64, s32 = f64.backend.state()[0], f32.backend.state()[0]
    fluid = s64.kind == FLUID
    bottom = fluid & (s64.x[:, 1] < 2 * params.dx)
    mean_diff = abs(s32.p[bottom].mean() - s64.p[bottom].mean()) / scale
    max_diff = np.abs(s32.p[fluid] - s64.p[fluid]).max() / scale
    print(f"bottom pressure float64 {s64.p[bottom].mean():.2f} Pa, float32 "
          f"{s32.p[bottom].mean():.2f} Pa; mean diff {mean_diff:.2e}, max diff {max_diff:.2e}"
          " (of rho0 g H)")
    assert mean_diff < mean_bound
    assert max_diff < 5e-3


def test_float32_body_trajectory_matches_float64():
    """Water-entry ball centre at t = 0.05 s (fully in) within dx/100 of float64.

    The ball integrates the sum of its 32 particles' reactions (float64 sums of
    float32 terms) in float64; the trajectory is an average over the whole wetted surface,
    so it is far less sensitive than any one particle. Measured on an H100: 1.8e-5 dx.
    """
    dx = 0.011
    f64, f32 = _run_pair("water-entry", 2, {"dx": dx}, 0.05)
    c64 = f64.backend.bodies_state().center[0]
    c32 = f32.backend.bodies_state().center[0]
    print(f"ball centre float64 {c64}, float32 {c32}, diff/dx = "
          f"{np.linalg.norm(c32 - c64) / dx:.3g}")
    assert np.linalg.norm(c32 - c64) < 0.01 * dx


# ----------------------------------------------------------------- determinism, memory, sync
def test_same_scene_twice_gives_bit_identical_results():
    """No floating-point atomics, a sort on unique keys, fixed-shape reductions: the same
    scene on the same device gives the same bits."""
    results = []
    for _ in range(2):
        sim = Simulation(cases.get("dam-break-body", 2, dx=0.0073, body_position_x=0.2),
                         backend="gpu", precision="float32")
        sim.run(1e9, max_steps=300, progress=False)
        particles, bodies = sim.backend.state()
        results.append((particles, bodies, sim.t))
    (p1, b1, t1), (p2, b2, t2) = results
    assert t1 == t2
    for name in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(p1, name), getattr(p2, name)), name
    for name in ("center", "velocity", "angle", "force", "torque"):
        assert np.array_equal(getattr(b1, name), getattr(b2, name)), name




GATHER_RUNS = [  # (case, dim, settings, CUDA graphs): every kind of gathered array
    ("dam-break-body", 2, {}, "0"),
    ("dam-break-body", 3, {}, "0"),
    ("dam-break-body", 2, {"integrator": "predictor-corrector", "density_method": "summation",
                           "boundary": "repulsive"}, "0"),  # summation: the poster's walls
    ("dam-break", 3, {"integrator": "verlet-dualsphysics"}, "0"),
    # the copies back from the scratch in captured graphs (a card's: graphs are not emulated)
    pytest.param("dam-break-body", 2, {}, "1", marks=pytest.mark.card),
]


@pytest.mark.parametrize("name,dim,settings,graphs", GATHER_RUNS,
                         ids=["2d", "3d", "2d-pc-summation", "3d-one-pass", "2d-graphs"])
def test_scratch_gather_gives_the_bits_of_the_double_buffered_gather(monkeypatch, name, dim,
                                                                     settings, graphs):
    """Gathering through one scratch buffer (gpu/layout.py, 'scratch') instead of into a
    second buffer of every array moves the same bytes to the same rows: runs agree to the
    bit, storage order and rates included, and the scratch layout holds fewer bytes."""
    from twinsph.gpu import layout
    from twinsph.gpu.layout import bytes_per_particle

    runs = {}
    for mode in ("double", "scratch"):
        monkeypatch.setattr(layout, "GATHER", mode)
        scene = cases.get(name, dim, dx=0.0146 if dim == 3 else 0.0073, **settings)
        sim = Simulation(scene, backend="gpu", precision="float32", cuda_graphs=graphs == "1")
        assert sim.backend.gather == sim.backend.particles.gather == mode
        sim.run(1e9, max_steps=101, progress=False)  # odd: the double buffers end swapped
        particles, bodies = sim.backend.state()
        runs[mode] = (sim, particles, bodies, sim.backend.derivatives(),
                      sim.backend.particles.original_id.get())
    (s1, p1, b1, d1, o1), (s2, p2, b2, d2, o2) = runs["double"], runs["scratch"]
    assert (s1.steps, s1.t) == (s2.steps, s2.t)
    assert np.array_equal(o1, o2)
    for name in ("x", "v", "rho", "p", "kind"):
        assert np.array_equal(getattr(p1, name), getattr(p2, name)), name
    for name in d1:
        assert np.array_equal(d1[name], d2[name]), name
    for name in ("center", "velocity", "angle", "force", "torque"):
        assert np.array_equal(getattr(b1, name), getattr(b2, name)), name
    fields = s1.backend.fields
    assert bytes_per_particle(fields, "scratch") < bytes_per_particle(fields, "double")


def test_float32_one_pass_dam_break_runs_through_with_the_lagged_diffusion():
    """The float32 one-pass dam break at a/50 stopped at step 2760 (particle 398 out of the
    density band: the odd-even mode the diffusion feeds, docs/decisions.md, *The one-pass
    float32 fault and delta_lagged*); with the
    diffusion from rho^{n-1} it reaches the sweep's end time, 0.32 s."""
    scene = cases.get("dam-break", 2, dx=0.146 / 50, integrator="verlet-dualsphysics",
                      delta_lagged=True)
    sim = Simulation(scene, backend="gpu", precision="float32")
    sim.run(0.32, progress=False)
    assert sim.t >= 0.32 and sim.steps > 9000


def test_scene_too_large_for_device_raises_memory_error(monkeypatch):
    """Before allocating, the backend compares its estimate with the free device memory
    (and, before the backend is built, twinsph.estimate does: its refusal is skipped here
    so that the backend's own check is the one tried)."""
    import cupy

    from twinsph import driver

    free = 1 << 20
    monkeypatch.setattr(cupy.cuda.runtime, "memGetInfo", lambda: (free, 80 << 30))
    monkeypatch.setattr(driver, "check_memory", lambda estimate: None)
    with pytest.raises(MemoryError) as caught:
        Simulation(cases.get("dam-break", 2), backend="gpu")
    message = str(caught.value)
    match = re.search(r"\((\d+) bytes needed.*\((\d+) bytes free\)", message)
    assert match, message
    needed, reported_free = int(match.group(1)), int(match.group(2))
    assert reported_free == free
    assert needed > free


@pytest.mark.parametrize("gather", ["double", "scratch"])
def test_device_arrays_after_set_up_are_what_the_layout_counts(monkeypatch, gather):
    """The live device arrays of a 3D float32 dam break after set-up are the layout's count
    (gpu/layout.py: each particle's arrays, each wall's frame row, the cell table), less
    the sort's double buffer of the keys, which lives only while the keys sort: within 3%
    (the few small arrays beside them, CuPy's rounding of each allocation)."""
    import cupy

    from twinsph.gpu import layout
    from twinsph.gpu.layout import (
        BYTES_PER_CELL,
        bytes_per_boundary_particle,
        bytes_per_particle,
    )

    monkeypatch.setattr(layout, "GATHER", gather)
    pool = cupy.get_default_memory_pool()
    pool.free_all_blocks()
    before = pool.used_bytes()
    sim = Simulation(cases.get("dam-break", 3, dx=0.146 / 16), backend="gpu",
                     precision="float32")
    live = pool.used_bytes() - before
    state = sim.backend.particles
    fields = sim.backend.fields
    assert not {"m", "frame_id", "cell_of"} & {f.name for f in fields}
    counted = (state.n * (bytes_per_particle(fields, gather) - 8)
               + len(state.boundary_rows) * bytes_per_boundary_particle(fields)
               + state.n_cells * BYTES_PER_CELL)
    print(f"{gather}: {live / state.n:.1f} B live per particle, counted "
          f"{counted / state.n:.1f}")
    assert counted <= live <= 1.03 * counted


@pytest.mark.card
def test_time_steps_do_not_synchronise_with_the_host():
    """Steps enqueue work only: no stage copies to the host (CuPy raises if one does)."""
    import cupyx

    if not hasattr(cupyx, "allow_synchronize"):
        pytest.skip("this CuPy has no cupyx.allow_synchronize")
    sim = Simulation(cases.get("water-entry", 2, dx=0.011), backend="gpu")
    sim.step()
    with cupyx.allow_synchronize(False):
        for _ in range(10):
            sim.step()
    sim._read_clock()
    assert sim.steps == 11 and sim.t > 0


def test_fault_reports_original_particle_index():
    """A NaN planted in one particle is reported with that particle's scene index."""
    scene = cases.get("hydrostatic", 2, dx=0.025)
    sim = Simulation(scene, backend="gpu", precision="float64")
    particles, bodies = sim.backend.state()
    target = int(np.flatnonzero(particles.kind == FLUID)[-7])
    particles.v[target, 0] = np.nan
    from twinsph.gpu.backend import GpuBackend

    gpu = GpuBackend(particles, bodies, sim.params, sim.plan, sim.domain, "float64")
    gpu.build_table()
    assert gpu.check() == (NOT_FINITE, target)


@pytest.mark.gpu
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_gpu_restart_mid_run_with_a_moving_body_ends_bit_identical(tmp_path, precision):
    """A water entry (the ball moving) checkpointed after 60 steps and restarted ends, after
    60 more, bit-identical to the uninterrupted 120-step run on the same device."""
    from dataclasses import fields as dataclass_fields

    from twinsph.checkpoint import write_checkpoint

    scene = cases.get("water-entry", dim=2, dx=0.11 / 6)
    whole = Simulation(scene, backend="gpu", precision=precision)
    whole.run(1.0, progress=False, max_steps=120)
    first = Simulation(scene, backend="gpu", precision=precision)
    first.run(1.0, progress=False, max_steps=60)
    path = write_checkpoint(tmp_path / "checkpoint.npz", first)
    second = Simulation.from_checkpoint(path)
    assert second.backend_name == "gpu" and second.backend.precision == precision
    second.run(1.0, progress=False, max_steps=60)
    pa, ba = whole.backend.state()
    pb, bb = second.backend.state()
    for f in dataclass_fields(pa):
        assert np.array_equal(getattr(pa, f.name), getattr(pb, f.name)), f.name
    for f in dataclass_fields(ba):
        assert np.array_equal(getattr(ba, f.name), getattr(bb, f.name)), f.name
    assert (whole.t, whole.dt, whole.steps) == (second.t, second.dt, second.steps)


@pytest.mark.gpu
def test_gpu_fault_names_the_step_it_happened_in_not_the_step_it_was_read():
    """A lone particle set just below the cell grid's top (lo + shape * cell_size, up to a
    cell above the domain bound), moving up, leaves the grid in step 1; the GPU reads its
    fault record up to read_interval steps later, but reports step 1 and that particle,
    like the reference."""
    from twinsph.grid import make_grid

    scene = cases.get("dam-break", dim=2, dx=0.146 / 8)
    reports = {}
    for backend in ("reference", "gpu"):
        sim = Simulation(scene, backend=backend,
                         precision=None if backend == "reference" else "float64")
        grid = make_grid(*sim.domain, sim.params.support, sim.params.periodic)
        top = grid.lo[1] + grid.shape[1] * grid.cell_size[1]
        if backend == "reference":
            sim.backend.particles.x[3, 1] = top - 1e-6
            sim.backend.particles.v[3] = (0.0, 5.0)
        else:
            import cupy

            st = sim.backend.particles
            row = int(cupy.flatnonzero(st.original_id == 3)[0])
            st.x[row, 1] = top - 1e-6
            st.v[row] = cupy.asarray([0.0, 5.0])
        with pytest.raises(Exception) as caught:
            sim.run(1.0, progress=False)
        reports[backend] = caught.value
    for fault in reports.values():
        assert fault.step == 1 and fault.particle == 3, str(fault)
        assert "step 1" in str(fault) and "left the domain" in str(fault)


GRAPH_RUNS = [
    ("dam-break-body", 2, {"dx": 0.0073, "body_position_x": 0.2}),  # walls, a body
    ("taylor-green", 2, {"dx": 0.04}),  # periodic, shifting, laminar viscosity
    ("water-entry", 2, {"dx": 0.011}),  # particles dropped on leaving
    ("dam-break-body", 3, {"dx": 0.0292, "body_size": (0.12, 0.12)}),
    ("dam-break-body", 2, {"dx": 0.0073, "body_position_x": 0.2,
                           "integrator": "predictor-corrector"}),
]


@pytest.mark.parametrize("name,dim,params", GRAPH_RUNS,
                         ids=[f"{r[0]}-{r[1]}d" + ("-pc" if "integrator" in r[2] else "")
                              for r in GRAPH_RUNS])
@pytest.mark.card
def test_cuda_graph_replays_equal_eager_steps(name, dim, params):
    """Steps replayed from a captured CUDA graph (gpu/graph.py) give the bits of the same
    steps launched one by one, and the step count, clock and dt agree."""
    runs = {}
    for graphs in ("1", "0"):
        sim = Simulation(cases.get(name, dim, **params), backend="gpu", precision="float32",
                         cuda_graphs=graphs == "1")
        sim.run(1e9, max_steps=157, progress=False)  # odd: eager steps between replays too
        particles, bodies = sim.backend.state()
        runs[graphs] = (sim, particles, bodies)
    (with_graphs, p1, b1), (eager, p2, b2) = runs["1"], runs["0"]
    assert with_graphs._step_graph.failure is None
    assert with_graphs._step_graph.launches > 0 and eager._step_graph is False
    assert (with_graphs.steps, with_graphs.t, with_graphs.dt) == (eager.steps, eager.t, eager.dt)
    for field in ("x", "v", "rho", "p", "kind"):
        assert np.array_equal(getattr(p1, field), getattr(p2, field)), field
    for field in ("center", "velocity", "angle", "force", "torque"):
        assert np.array_equal(getattr(b1, field), getattr(b2, field)), field
    assert with_graphs.backend.lost == eager.backend.lost


@pytest.mark.card
def test_cuda_graph_replays_mixed_with_eager_steps_equal_eager_steps():
    """Sampling, output and odd step counts put eager steps between replays: the replays
    then go on from the clock and dt those steps left (not from the last replay's)."""
    counts = [50, 3, 1, 2, 5, 4, 1, 1, 7, 2, 3, 6, 1]
    runs = {}
    for graphs in ("1", "0"):
        sim = Simulation(cases.get("dam-break-body", 2, dx=0.0073, body_position_x=0.2),
                         backend="gpu", precision="float32", cuda_graphs=graphs == "1")
        for count in counts:
            sim._advance(count)
            sim._read_clock()
        runs[graphs] = (sim, *sim.backend.state())
    (graphed, p1, b1), (eager, p2, b2) = runs["1"], runs["0"]
    assert graphed._step_graph.launches > 0
    assert (graphed.steps, graphed.t, graphed.dt) == (eager.steps, eager.t, eager.dt)
    for field in ("x", "v", "rho", "p"):
        assert np.array_equal(getattr(p1, field), getattr(p2, field)), field
    for field in ("center", "velocity", "angle"):
        assert np.array_equal(getattr(b1, field), getattr(b2, field)), field


def test_gpu_backend_implements_the_whole_backend_interface():
    from twinsph.interface import Backend

    sim = Simulation(cases.get("dam-break", 2, dx=0.146 / 6), backend="gpu")
    assert isinstance(sim.backend, Backend)
    flags = sim.backend.find_surface()
    assert flags.shape == (sim.backend.particles.n,) and flags.sum() > 0
