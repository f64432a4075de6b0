"""The shipped cases: their API, checks, geometry, initial fields, gauges and defaults.

Scenes are built, not run, except for a three-step smoke run of each 2D case and a short 3D
run of dam-break-box through the command line, which writes its gauges.
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.cases import dam_break_box
from twinsph.cli import main
from twinsph.driver import Simulation
from twinsph.geometry import body_surface, build_particles
from twinsph.particles import BODY, FLUID, WALL
from twinsph.scene import PARAMETER_DOCS

G = 9.81
A = 0.146  # dam-break column width [m]

#: Coarse settings per case that keep every 3D scene small.
COARSE = {
    "dam-break": {"dx": A / 8},
    "dam-break-body": {"dx": A / 8},
    "dam-break-box": {"dx": 0.161 / 4},
    "water-entry": {"dx": 0.11 / 5},
    "hydrostatic": {"dx": 0.5 / 8},
    "taylor-green": {2: {"dx": 1.0 / 16}, 3: {"dx": 2.0 * math.pi / 12}},
}


def coarse(name, dim):
    settings = COARSE[name]
    return settings.get(dim, settings)


def particles_of(scene):
    particles, bodies = build_particles(scene, scene.resolve())
    return particles, bodies


def test_names_lists_the_six_cases():
    assert cases.names() == [
        "dam-break",
        "dam-break-body",
        "dam-break-box",
        "water-entry",
        "hydrostatic",
        "taylor-green",
    ]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", cases.names())
def test_every_case_builds_at_coarse_dx(name, dim):
    scene = cases.get(name, dim, **coarse(name, dim))
    particles, _ = particles_of(scene)
    assert scene.dim == dim
    assert particles.x.shape[1] == dim
    assert 0 < particles.count(FLUID) < 20_000
    assert np.isfinite(particles.p).all()


def test_no_case_parameter_shadows_a_scheme_parameter():
    for info in cases.all_info(dim=3):
        shared = set(info.parameters) & (set(PARAMETER_DOCS) | {"dx", "preset"})
        assert not shared, info.name


def test_cases_use_only_the_scene_model():
    folder = Path(cases.__file__).parent
    for source in folder.glob("*.py"):
        text = source.read_text()
        for forbidden in ("reference", "gpu"):
            assert f"from ..{forbidden}" not in text, source.name
            assert f"twinsph.{forbidden}" not in text, source.name


def test_unknown_case_raises_naming_the_case():
    with pytest.raises(ValueError, match=r"case='dam_break'.*'dam-break'"):
        cases.get("dam_break")


def test_unknown_parameter_raises_naming_it():
    with pytest.raises(ValueError, match=r"parameter='column_widht'.*column_width"):
        cases.get("dam-break", column_widht=0.1)


@pytest.mark.parametrize(
    ("name", "dim", "params", "field"),
    [
        ("dam-break", 2, {"column_width": -0.1}, "column_width"),
        ("dam-break", 2, {"column_height": 0.0}, "column_height"),
        ("dam-break", 2, {"column_width": "wide"}, "column_width"),
        ("dam-break", 2, {"tank_length": 0.1}, "tank_length"),
        ("dam-break", 2, {"tank_height": 0.2}, "tank_height"),
        ("dam-break", 2, {"depth_z": 0.1}, "depth_z"),
        ("dam-break", 2, {"dx": 0.1}, "dx"),
        ("dam-break", 2, {"dx": -1.0}, "dx"),
        ("dam-break", 4, {}, "dim"),
        ("dam-break", 2, {"preset": "tall"}, "preset"),
        ("dam-break-body", 2, {"body_size": (0.05,)}, "body_size"),
        ("dam-break-body", 2, {"body_position_x": 0.15}, "body_position_x"),
        ("dam-break-body", 2, {"body_position_x": 0.58}, "body_position_x"),
        ("dam-break-body", 3, {"body_depth_z": 0.2}, "body_depth_z"),
        ("dam-break-body", 2, {"body_density": float("nan")}, "body_density"),
        ("water-entry", 2, {"diameter": 2.0}, "diameter"),
        ("water-entry", 2, {"entry_speed": -1.0}, "entry_speed"),
        ("water-entry", 2, {"tank_height": 0.2}, "tank_height"),
        ("hydrostatic", 2, {"water_depth": float("inf")}, "water_depth"),
        ("hydrostatic", 2, {"preset": "deep"}, "preset"),
        ("taylor-green", 2, {"reynolds": 0}, "reynolds"),
        ("taylor-green", 2, {"dx": 0.03}, "dx"),
        ("taylor-green", 2, {"cfl": 2.0}, "cfl"),
    ],
)
def test_bad_value_raises_naming_the_field(name, dim, params, field):
    with pytest.raises(ValueError, match=rf"^{re.escape(field)}(\[\d\])?="):
        cases.get(name, dim, **params)


def test_square_preset_makes_the_column_as_high_as_wide():
    scene = cases.get("dam-break", preset="square", dx=A / 10)
    (box,) = scene.fluid_boxes
    assert box.hi[1] - box.lo[1] == pytest.approx(box.hi[0] - box.lo[0])
    assert box.hi[0] == pytest.approx(A)


def test_buchner_preset_sets_its_tank_and_column():
    params = cases.case_parameters("dam-break", preset="buchner")
    assert params["column_height"] == pytest.approx(0.6)
    assert params["column_width"] == pytest.approx(1.2)
    assert params["tank_length"] == pytest.approx(5.366 * 0.6)
    assert params["dx"] == pytest.approx(0.6 / 20)  # min(a, H) / 20
    assert cases.suggested_t_end("dam-break", preset="buchner") == pytest.approx(
        7.5 * math.sqrt(0.6 / G)
    )


def test_explicit_parameter_overrides_the_preset():
    params = cases.case_parameters("dam-break", preset="square", column_height=0.2)
    assert params["column_height"] == 0.2
    assert params["column_width"] == pytest.approx(A)


@pytest.mark.parametrize("dim", [2, 3])
def test_dam_break_column_sits_in_the_tank_corner(dim):
    dx = A / 8
    scene = cases.get("dam-break", dim, dx=dx)
    particles, _ = particles_of(scene)
    fluid = particles.x[particles.kind == FLUID]
    walls = particles.x[particles.kind == WALL]
    np.testing.assert_allclose(fluid.min(axis=0), 0.5 * dx)
    assert fluid[:, 0].max() == pytest.approx(A - 0.5 * dx)
    assert fluid[:, 1].max() == pytest.approx(2 * A - 0.5 * dx)
    (tank,) = scene.tanks
    np.testing.assert_allclose(tank.lo, 0.0)
    assert tank.hi[:2] == pytest.approx((4 * A, 6 * A))
    # the open top where it was asked for: the walls' layers (boundary 'adami') sit on the
    # fluid's lattice, their top row half a spacing below the tank's top
    assert walls[:, 1].max() == pytest.approx(6 * A - 0.5 * dx)
    assert walls[:, 0].max() >= 4 * A


@pytest.mark.parametrize("dim", [2, 3])
def test_dam_break_body_rests_on_the_floor_with_contact_carrying_its_weight(dim):
    """The repulsive walls (the poster's) hold the box where their law carries its weight;
    the bodies that carry pressure rest on the contact springs (tests/test_adami_bodies.py)."""
    scene = cases.get("dam-break-body", dim, **coarse("dam-break-body", dim),
                      boundary="repulsive")
    params = scene.resolve()
    particles, bodies = particles_of(scene)
    floor = particles.x[particles.kind == WALL, 1].min()
    gap = particles.x[particles.kind == BODY, 1].min() - floor
    assert 0.0 < gap < 2.0 * params.h
    sim = Simulation(scene, backend="reference")
    state = sim.backend.bodies_state()
    np.testing.assert_allclose(state.contact_force[0, 1], bodies.mass[0] * G, rtol=1e-6)


@pytest.mark.parametrize("dim", [2, 3])
def test_water_entry_ball_touches_the_surface_moving_at_the_entry_speed(dim):
    depth, speed, dx = 0.3, 2.955, 0.11 / 5
    scene = cases.get("water-entry", dim, dx=dx)
    particles, bodies = particles_of(scene)
    on_ball = particles.kind == BODY
    (ball,) = scene.bodies
    assert ball.center[1] - ball.size[0] == pytest.approx(depth, abs=1e-12)
    # the ball's outer layer lies half a spacing inside its surface (boundary 'adami'); the
    # circle's ring has a particle at its lowest point, the sphere's Fibonacci shell close by
    inset = 0.5 * dx
    assert depth + inset - 1e-12 <= particles.x[on_ball, 1].min() < depth + inset + 0.5 * dx
    assert particles.x[particles.kind == FLUID, 1].max() < depth
    expected = np.zeros(dim)
    expected[1] = -speed
    np.testing.assert_allclose(bodies.velocity[0], expected)
    np.testing.assert_allclose(particles.v[on_ball], np.tile(expected, (on_ball.sum(), 1)))
    assert bodies.center[0, 0] == pytest.approx(0.5)
    assert scene.resolve().u_ref == speed


@pytest.mark.parametrize("dim", [2, 3])
def test_taylor_green_has_zero_mean_momentum(dim):
    scene = cases.get("taylor-green", dim, **coarse("taylor-green", dim))
    particles, _ = particles_of(scene)
    mean = (particles.m[:, None] * particles.v).sum(axis=0) / particles.m.sum()
    np.testing.assert_allclose(mean, 0.0, atol=1e-12)
    assert np.abs(particles.v).max() > 0.5


def test_taylor_green_starts_with_the_analytic_velocity():
    scene = cases.get("taylor-green", dx=1.0 / 20)
    particles, _ = particles_of(scene)
    x, y = particles.x[:, 0], particles.x[:, 1]
    np.testing.assert_allclose(particles.v[:, 0], -np.cos(2 * np.pi * x) * np.sin(2 * np.pi * y))
    np.testing.assert_allclose(particles.v[:, 1], np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y))
    assert len(x) == 400
    assert x.min() == pytest.approx(0.025) and x.max() == pytest.approx(0.975)


def test_taylor_green_scheme_settings():
    params = cases.get("taylor-green").resolve()
    assert params.nu == pytest.approx(1.0 / 100)
    assert params.alpha == 0.0
    assert params.c0 == 10.0
    assert params.p_background == pytest.approx(1000.0 * 1.0**2)  # rho0 U^2
    assert params.gravity == (0.0, 0.0)
    assert params.periodic == (0, 1)
    assert params.domain == ((0.0, 0.0), (1.0, 1.0))


def test_taylor_green_background_pressure_follows_velocity_and_overridden_rho0():
    params = cases.get("taylor-green", velocity=2.0, rho0=1.0).resolve()
    assert params.p_background == pytest.approx(4.0)
    assert params.c0 == pytest.approx(20.0)
    assert cases.get("taylor-green", p_background=0.0).resolve().p_background == 0.0


def test_taylor_green_3d_is_the_classic_field_on_a_2pi_cube():
    scene = cases.get("taylor-green", 3, dx=2 * math.pi / 12)
    particles, _ = particles_of(scene)
    x, y, z = particles.x.T
    np.testing.assert_allclose(particles.v[:, 0], np.sin(x) * np.cos(y) * np.cos(z))
    np.testing.assert_allclose(particles.v[:, 1], -np.cos(x) * np.sin(y) * np.cos(z))
    np.testing.assert_allclose(particles.v[:, 2], 0.0)
    assert scene.resolve().domain[1] == pytest.approx((2 * math.pi,) * 3)


@pytest.mark.parametrize("dim", [2, 3])
def test_hydrostatic_initial_pressure_is_rho0_g_depth(dim):
    H = 0.5
    scene = cases.get("hydrostatic", dim, dx=H / 25 if dim == 2 else H / 8)
    particles, _ = build_particles(scene, scene.resolve())
    fluid = particles.kind == FLUID
    expected = 1000.0 * G * (H - particles.x[fluid, 1])
    np.testing.assert_allclose(particles.p[fluid], expected, rtol=1e-6)
    assert np.all(particles.v == 0.0)


def test_hydrostatic_leaves_damping_off_but_accepts_it():
    assert cases.get("hydrostatic").resolve().damping_time == 0.0
    assert cases.get("hydrostatic", damping_time=0.5).resolve().damping_time == 0.5


DOCUMENTED_C0 = {
    "dam-break": 10 * math.sqrt(2 * G * 2 * A),
    "dam-break-body": 10 * math.sqrt(2 * G * 2 * A),
    "dam-break-box": 10 * math.sqrt(2 * G * 0.55),
    "water-entry": 10 * 2.955,
    "hydrostatic": 10 * math.sqrt(2 * G * 0.5),
    "taylor-green": 10.0,
}


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", cases.names())
def test_resolved_c0_is_the_documented_default(name, dim):
    info = cases.info(name, dim)
    assert info.c0 == pytest.approx(DOCUMENTED_C0[name], rel=1e-12)
    scene = cases.get(name, dim, **coarse(name, dim))
    assert scene.resolve().c0 == pytest.approx(info.c0, rel=1e-12)


def test_info_documents_every_parameter_with_units():
    for info in cases.all_info(dim=3):
        assert info.summary and "\n" not in info.summary
        assert info.t_end > 0 and info.dx > 0 and info.sources
        for name, (_, doc) in info.parameters.items():
            assert doc, name
    assert "depth_z" not in cases.info("dam-break", dim=2).parameters
    assert set(cases.info("dam-break").presets) == {"martin-moyce", "square", "buchner"}


def test_default_spacings_and_run_lengths():
    assert cases.info("dam-break").dx == pytest.approx(A / 20)
    assert cases.info("water-entry").dx == pytest.approx(0.11 / 20)
    assert cases.info("hydrostatic").dx == pytest.approx(0.5 / 25)
    assert cases.info("taylor-green").dx == pytest.approx(1.0 / 50)
    assert cases.info("hydrostatic").t_end == pytest.approx(2.0)
    assert cases.info("water-entry").t_end == pytest.approx(2 * math.sqrt(0.11 / G))
    assert cases.info("water-entry").scheme == {"u_ref": 2.955, "on_leave": "drop"}


@pytest.mark.parametrize("name", ["dam-break", "dam-break-body", "water-entry", "hydrostatic",
                                  "taylor-green"])
def test_cases_without_gauges_of_their_own_give_none(name):
    assert cases.gauges(name, 2) is None


def test_scheme_override_replaces_the_case_setting():
    assert cases.get("water-entry", u_ref=5.0).resolve().c0 == pytest.approx(50.0)
    assert cases.get("dam-break", c0=40.0).resolve().c0 == 40.0


@pytest.mark.parametrize("name", cases.names())
def test_three_steps_of_each_2d_case_run(name):
    scene = cases.get(name, 2, **coarse(name, 2))
    result = twinsph.simulate(scene, backend="reference", t_end=1.0, progress=False, max_steps=3)
    assert result.steps == 3
    assert np.isfinite(result.x).all() and np.isfinite(result.v).all()


# --------------------------------------------------------------------------- dam-break-box
BOX = "dam-break-box"
BOX_COARSEST_DX = 0.161 / 4  # 4 spacings across the box, the coarsest the case takes
BOX_LO, BOX_HI = (0.6635, 0.0, 0.2985), (0.8245, 0.161, 0.7015)
BOX_TANK = (3.22, 1.0, 1.0)


def box_case_particles(dim, dx=BOX_COARSEST_DX):
    scene = cases.get(BOX, dim, dx=dx)
    particles, bodies = build_particles(scene, scene.resolve())
    return scene, particles, bodies


def test_dam_break_box_is_listed_with_its_defaults(capsys):
    assert BOX in cases.names()
    assert main(["cases", "--dim", "3"]) == 0
    assert f"{BOX}: " in capsys.readouterr().out
    info = cases.info(BOX, 3)
    assert info.dx == pytest.approx(0.0161)  # box height / 10
    assert info.t_end == 1.0
    assert info.c0 == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.55))
    # the wall model and the rest: the scene's defaults; splash over the open top is dropped
    assert info.scheme == {"on_leave": "drop"}
    assert any("Kleefsman" in source for source in info.sources)


def test_dam_break_box_refuses_a_spacing_coarser_than_a_quarter_of_the_box():
    with pytest.raises(ValueError, match=r"^dx=0.05 .*box length / 4"):
        cases.get(BOX, 3, dx=0.05)


@pytest.mark.parametrize("dim", [2, 3])
def test_dam_break_box_column_fills_the_far_end_lattice_by_lattice(dim):
    scene, particles, _ = box_case_particles(dim)
    dx = scene.dx
    fluid = particles.x[particles.kind == FLUID]
    extent = (1.228, 0.55, 1.0)[:dim]
    counts = [round(length / dx) for length in extent]
    assert len(fluid) == math.prod(counts)  # the box is far from the column: none displaced
    assert len(fluid) == pytest.approx(math.prod(extent) / dx**dim, rel=0.1)
    assert fluid[:, 0].min() == pytest.approx(3.22 - 1.228 + 0.5 * dx)
    assert fluid[:, 0].max() < 3.22
    np.testing.assert_allclose(fluid[:, 1:].min(axis=0), 0.5 * dx)
    (tank,) = scene.tanks
    np.testing.assert_allclose(tank.lo, 0.0)
    np.testing.assert_allclose(tank.hi, BOX_TANK[:dim])


@pytest.mark.parametrize("dim", [2, 3])
def test_dam_break_box_stands_fixed_on_the_floor_where_the_benchmark_puts_it(dim):
    """Its layers (boundary 'adami') fill the box from half a spacing inside its faces, on
    the floor's lattice: the floor's top row half a spacing below the box's bottom face."""
    scene, particles, _ = box_case_particles(dim)
    (spec,) = scene.bodies
    assert spec.fixed
    dx = scene.dx
    lo, hi = np.asarray(BOX_LO[:dim]), np.asarray(BOX_HI[:dim])
    counts = np.round((hi - lo) / dx)  # each axis's spacing (hi - lo) / count, ~dx
    spacing = (hi - lo) / counts
    on_box = particles.x[particles.kind == BODY]
    np.testing.assert_allclose(on_box.min(axis=0), lo + 0.5 * spacing, atol=1e-12)
    np.testing.assert_allclose(on_box.max(axis=0), hi - 0.5 * spacing, atol=1e-12)
    wall = particles.x[particles.kind == WALL]
    under_box = np.all((wall[:, ::2] > lo[::2]) & (wall[:, ::2] < hi[::2]), axis=1)  # x, z
    assert wall[under_box, 1].max() == pytest.approx(-0.5 * dx)
    # 4 spacings across, within a support (3 dx) of a face everywhere: filled whole
    assert len(on_box) == int(np.prod(counts))
    # each box particle carries the water's mass of its lattice cell, as a wall particle
    # (a fluid particle) carries rho0 dx^d
    np.testing.assert_allclose(particles.m[particles.kind == BODY], 1000.0 * np.prod(spacing))
    np.testing.assert_allclose(particles.m[particles.kind == WALL], 1000.0 * dx**dim)


def test_dam_break_box_with_the_repulsive_walls_is_its_surface_on_the_faces():
    scene = cases.get(BOX, 3, dx=BOX_COARSEST_DX, boundary="repulsive")
    particles, _ = build_particles(scene, scene.resolve())
    (spec,) = scene.bodies
    on_box = particles.x[particles.kind == BODY]
    np.testing.assert_allclose(on_box.min(axis=0), BOX_LO, atol=1e-12)
    np.testing.assert_allclose(on_box.max(axis=0), BOX_HI, atol=1e-12)
    floor = particles.x[particles.kind == WALL, 1].min()
    assert floor == pytest.approx(-scene.dx)  # the floor's row, dx below the box's bottom
    assert len(on_box) == len(body_surface("box", spec.size, scene.dx).x)
    # each box particle carries a wall particle's (a fluid particle's) mass rho0 dx^d
    np.testing.assert_allclose(particles.m[particles.kind == BODY], 1000.0 * scene.dx**3)
    np.testing.assert_allclose(particles.m[particles.kind == WALL], 1000.0 * scene.dx**3)


def test_dam_break_box_probes_sit_a_spacing_off_the_front_face_and_the_top():
    dx = BOX_COARSEST_DX
    points = np.asarray(cases.gauges(BOX, 3, dx=dx).pressure_points)
    front, top = points[:4], points[4:]
    np.testing.assert_allclose(front[:, 0], 0.8245 + dx)
    np.testing.assert_allclose(front[:, 1], [0.021, 0.061, 0.101, 0.141])
    np.testing.assert_allclose(top[:, 0], [0.8035, 0.7635, 0.7235, 0.6835])
    np.testing.assert_allclose(top[:, 1], 0.161 + dx)
    np.testing.assert_allclose(points[:, 2], 0.5)
    # over the face each probe belongs to, outside the box, inside the tank
    assert np.all((front[:, 1] > 0) & (front[:, 1] < 0.161))
    assert np.all((top[:, 0] > 0.6635) & (top[:, 0] < 0.8245))
    lo, hi = np.asarray(BOX_LO), np.asarray(BOX_HI)
    outside = np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1)
    np.testing.assert_allclose(outside, dx)
    assert np.all((points > 0) & (points < BOX_TANK))


def test_dam_break_box_probes_are_a_spacing_from_the_box_particles():
    scene, particles, _ = box_case_particles(3)
    points = np.asarray(cases.gauges(BOX, 3, dx=scene.dx).pressure_points)
    on_box = particles.x[particles.kind == BODY]
    nearest = np.linalg.norm(points[:, None, :] - on_box[None, :, :], axis=2).min(axis=1)
    # a spacing off the face, and the box's outer layer half a spacing inside it (boundary
    # 'adami'): at least 1.5 dx, at most that and half the lattice's diagonal across the face
    dx = scene.dx
    assert np.all(nearest >= 1.5 * dx * (1 - 1e-9))
    assert np.all(nearest <= np.hypot(1.5 * dx, 0.5 * math.sqrt(2) * dx) * (1 + 1e-9))


def test_dam_break_box_2d_gauges_are_the_centre_plane_of_the_3d_ones():
    gauges_2d, gauges_3d = (cases.gauges(BOX, dim, dx=BOX_COARSEST_DX) for dim in (2, 3))
    np.testing.assert_allclose(np.asarray(gauges_2d.pressure_points),
                               np.asarray(gauges_3d.pressure_points)[:, :2])
    assert gauges_2d.height_at == [0.496, 0.992, 1.488, 2.638]
    assert gauges_3d.height_at == [(x, 0.5) for x in gauges_2d.height_at]  # the centre line
    assert list(dam_break_box.PRESSURE_SENSORS) == [f"P{k}" for k in range(1, 9)]
    assert list(dam_break_box.HEIGHT_GAUGES) == ["H1", "H2", "H3", "H4"]


def test_a_short_3d_dam_break_box_run_writes_its_gauges_to_gauges_csv(tmp_path):
    dx = BOX_COARSEST_DX
    code = main(["run", BOX, "--dim", "3", "--dx", str(dx), "--t-end", "0.001",
                 "--no-progress", "--out", str(tmp_path)])
    assert code == 0
    table = np.genfromtxt(tmp_path / "gauges.csv", delimiter=",", names=True)
    names = table.dtype.names
    assert [n for n in names if n.startswith("p_")] == [f"p_{k}_Pa" for k in range(8)]
    assert [n for n in names if n.startswith("height_")] == [f"height_{k}_m" for k in range(4)]
    assert len(table) >= 2
    # the column stands at rest in the reservoir: H4 reads its top; the rest of the tank is dry
    assert table["height_3_m"][0] == pytest.approx(round(0.55 / dx) * dx, abs=1e-9)
    assert np.isnan(table["height_0_m"]).all() and np.isnan(table["p_0_Pa"]).all()
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["gauges"]["p_0 [Pa]"]["point"] == pytest.approx([0.8245 + dx, 0.021, 0.5])
    assert record["gauges"]["height_3 [m]"]["x"] == 2.638
