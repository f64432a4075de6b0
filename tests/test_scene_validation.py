"""A scene is checked whole before anything is allocated: shapes in conflict, values of the
wrong type, scales that are not physical and gravity off the y axis are each refused by name
(or follow a documented rule), and a run's cost can be estimated from the shapes alone."""

from __future__ import annotations

import math
import signal
import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest

import twinsph
import twinsph.cases
from twinsph.geometry import build_particles, default_domain
from twinsph.particles import BODY, FLUID, WALL
from twinsph.recorder import MAX_SNAPSHOTS, Recorder, check_interval
from twinsph.scene import Scene, check_run_settings, estimate_scene, require_scene

DX = 0.05


def _tank_scene(**params) -> Scene:
    return Scene(2, DX, **params).add_tank((0.0, 0.0), (1.0, 1.0))


def _refused(scene: Scene, *parts: str) -> str:
    with pytest.raises(ValueError) as excinfo:
        scene.resolve()
    message = str(excinfo.value)
    for part in parts:
        assert part in message, message
    return message


def _counts(scene: Scene) -> dict[str, int]:
    particles, _ = build_particles(scene, scene.resolve())
    return {"fluid": particles.count(FLUID), "wall": particles.count(WALL),
            "body": particles.count(BODY)}


# ------------------------------------------------------------------ geometry
def test_fluid_outside_the_tank_is_refused_naming_both():
    scene = _tank_scene().add_fluid_box((2.0, 0.0), (2.3, 0.3))
    _refused(scene, "fluid_box[0]", "outside tank[0]", "along x to 2.275 m")


def test_fluid_reaching_into_a_wall_is_refused_naming_the_wall():
    scene = _tank_scene().add_fluid_box((0.9, 0.0), (1.2, 0.3))
    _refused(scene, "fluid_box[0]", "into the upper x wall of tank[0]", "along x to 1.175 m",
             "face at x = 1 m")


def test_fluid_below_the_floor_is_refused():
    scene = _tank_scene().add_fluid_box((0.2, -0.4), (0.5, -0.1))
    _refused(scene, "fluid_box[0]", "below the floor of tank[0]")


def test_fluid_cutting_the_floor_is_refused():
    scene = _tank_scene().add_fluid_box((0.2, -0.2), (0.5, 0.3))
    _refused(scene, "fluid_box[0]", "into the floor of tank[0]", "along y to -0.175 m")


def test_two_identical_fluid_boxes_are_refused():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_fluid_box((0.0, 0.0), (0.3, 0.3))
    _refused(scene, "fluid_box[1]", "overlaps fluid_box[0]", "twice")


def test_overlapping_fluid_boxes_are_refused_naming_the_overlap():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_fluid_box((0.2, 0.0), (0.5, 0.3))
    _refused(scene, "fluid_box[1]", "overlaps fluid_box[0]", "(0.2, 0) .. (0.3, 0.3)")


def test_fluid_boxes_sharing_a_face_are_accepted_with_every_particle_once():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_fluid_box((0.3, 0.0), (0.5, 0.3))
    assert _counts(scene)["fluid"] == 6 * 6 + 4 * 6


def test_fluid_filling_the_tank_up_to_its_faces_is_accepted():
    # the documented rule: flush with the faces, and a width that is not a whole number of
    # spacings (its last particle rounds to within dx/2 of the face) both run
    for width in (1.0, 0.99, 1.0 - 0.5 * DX):
        scene = _tank_scene().add_fluid_box((0.0, 0.0), (width, 0.3))
        assert _counts(scene)["fluid"] == round(width / DX) * 6


def test_fluid_overhanging_a_face_by_more_than_half_a_spacing_is_refused():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (1.0 + 0.6 * DX, 0.3))
    _refused(scene, "fluid_box[0]", "upper x wall of tank[0]")


def test_fluid_above_the_open_top_is_accepted():
    scene = _tank_scene().add_fluid_box((0.4, 1.2), (0.6, 1.4))
    assert _counts(scene)["fluid"] == 16


def test_overlapping_tanks_are_refused():
    scene = _tank_scene().add_tank((0.5, 0.0), (1.5, 1.0))
    scene.add_fluid_box((0.0, 0.0), (0.3, 0.3))
    _refused(scene, "tank[1]", "overlaps tank[0]")


@pytest.mark.parametrize("boundary,depth", [("adami", 3 * DX), ("repulsive", DX)])
def test_tanks_whose_walls_touch_are_refused_and_tanks_apart_accepted(boundary, depth):
    """`depth`: how far the walls reach beyond a face, ceil(2h/dx) = 3 layers at h/dx = 1.5
    for the walls that carry pressure, the one row at dx for the repulsive walls."""
    touching = _tank_scene(boundary=boundary).add_tank((1.0 + 2 * depth, 0.0), (2.0, 1.0))
    _refused(touching, "tank[1]", "overlaps tank[0]")
    apart = _tank_scene(c0=10.0, boundary=boundary).add_tank((1.0 + 2 * depth + DX, 0.0),
                                                               (2.0, 1.0))
    apart.resolve()


def test_body_outside_the_tank_is_refused():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_body("circle", (3.0, 0.5), 0.1, density=500.0)
    _refused(scene, "body[0]", "('circle', (3.0, 0.5), 0.1)", "outside tank[0]")


def test_body_cutting_a_wall_is_refused():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_body("circle", (0.95, 0.5), 0.1, density=500.0)
    _refused(scene, "body[0]", "cutting the upper x wall of tank[0]", "along x to 1.05 m")


def test_body_resting_on_the_floor_is_accepted():
    scene = _tank_scene(c0=10.0).add_body("rectangle", (0.5, 0.1), (0.2, 0.2), density=500.0)
    scene.resolve()


def test_overlapping_bodies_are_refused():
    scene = _tank_scene().add_body("circle", (0.3, 0.5), 0.1, density=500.0)
    scene.add_body("rectangle", (0.45, 0.5), (0.2, 0.2), density=500.0)
    _refused(scene, "body[1]", "overlaps body[0]")


def test_two_coincident_particles_are_refused():
    x = np.array([[0.5, 0.5], [0.6, 0.5], [0.5, 0.5]])
    with pytest.raises(ValueError) as excinfo:
        _tank_scene().add_fluid_particles(x, np.zeros_like(x))
    for part in ("fluid_particles[0]", "row 2 at (0.5, 0.5)", "row 0", "coincide"):
        assert part in str(excinfo.value)


def test_particles_coinciding_with_those_placed_before_are_refused():
    x = np.array([[0.5, 0.5], [0.6, 0.5]])
    scene = _tank_scene().add_fluid_particles(x, np.zeros_like(x))
    with pytest.raises(ValueError, match=r"fluid_particles\[1\].*row 0 at \(0\.6, 0\.5"):
        scene.add_fluid_particles(x[1:] + 1e-9, np.zeros_like(x[1:]))


def test_coincident_particles_are_found_among_many_and_near_ones_accepted():
    rng = np.random.default_rng(7)
    x = np.stack(np.meshgrid(np.arange(30) * DX, np.arange(20) * DX), axis=-1).reshape(-1, 2)
    x = x + rng.uniform(-0.5, 0.5, x.shape) * DX  # a perturbed lattice, as benchmarks/stress.py
    x[300] = x[301] + 0.01 * DX  # near, not coincident: the user's to place
    Scene(2, DX, c0=1.0).add_fluid_particles(x, np.zeros_like(x)).resolve()
    x[417] = x[23] + 1e-9 * DX
    with pytest.raises(ValueError, match="row 417 .* row 23 "):
        Scene(2, DX, c0=1.0).add_fluid_particles(x, np.zeros_like(x))


def test_placed_particles_inside_a_fluid_box_are_refused():
    x = np.array([[0.125, 0.125]])
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3))
    scene.add_fluid_particles(x, np.zeros_like(x))
    _refused(scene, "fluid_particles[0]", "inside fluid_box[0]")


def test_conflicts_are_refused_before_any_particle_is_made(monkeypatch):
    def no_allocation(*args):
        raise AssertionError("build_particles was called before the scene was checked")

    monkeypatch.setattr(twinsph.driver, "build_particles", no_allocation)
    scene = _tank_scene().add_fluid_box((2.0, 0.0), (2.3, 0.3))
    with pytest.raises(ValueError, match="outside tank"):
        twinsph.Simulation(scene, backend="reference")


# ------------------------------------------------------------------ strict types
@pytest.mark.parametrize("value", ["no", "False", 1, 0, None])
def test_fixed_must_be_a_bool(value):
    with pytest.raises(ValueError) as excinfo:
        _tank_scene().add_body("circle", (0.5, 0.5), 0.1, density=500.0, fixed=value)
    assert "body.fixed" in str(excinfo.value) and repr(value) in str(excinfo.value)


@pytest.mark.parametrize("value", ["False", "True", 1, None])
def test_hydrostatic_must_be_a_bool(value):
    with pytest.raises(ValueError) as excinfo:
        _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3), hydrostatic=value)
    assert "fluid_box[0].hydrostatic" in str(excinfo.value)


def test_numpy_bools_are_booleans():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3), hydrostatic=np.bool_(True))
    assert scene.fluid_boxes[0].hydrostatic is True


@pytest.mark.parametrize("name, value", [("alpha", "0.5"), ("c0", "10"), ("gravity", "0,-9.81"),
                                         ("rho0", True), ("nu", b"1"), ("cfl", [0.2])])
def test_numbers_given_as_strings_or_bools_are_refused_naming_the_field(name, value):
    with pytest.raises(ValueError) as excinfo:
        Scene(2, DX, **{name: value})
    assert str(excinfo.value).startswith(name)


def test_dx_as_a_string_is_refused():
    with pytest.raises(ValueError, match=r"^dx='0.01'"):
        Scene(2, "0.01")


def test_numpy_numbers_are_accepted():
    scene = Scene(2, np.float32(0.05), alpha=np.float64(0.1), gravity=np.array([0.0, -9.81]))
    assert scene.dx == pytest.approx(0.05) and scene._params["alpha"] == 0.1


@pytest.mark.parametrize("value, valid", [(True, "True names no axis"), (0.5, "axes among"),
                                          ("x", "axes among"), ((0, 0.5), "axes among")])
def test_periodic_needs_axes(value, valid):
    with pytest.raises(ValueError) as excinfo:
        Scene(2, DX, periodic=value)
    assert "periodic=" in str(excinfo.value) and valid in str(excinfo.value)


def test_numpy_velocity_of_the_right_shape_is_accepted_and_else_refused_by_name():
    scene = _tank_scene().add_fluid_box((0.0, 0.0), (0.3, 0.3), velocity=np.array([1.0, 0.0]))
    assert scene.fluid_boxes[0].velocity == (1.0, 0.0)
    with pytest.raises(ValueError, match=r"fluid_box\[1\]\.velocity"):
        scene.add_fluid_box((0.5, 0.0), (0.8, 0.3), velocity=np.zeros(3))
    with pytest.raises(ValueError, match=r"body\.velocity.*shape \(2,\)"):
        scene.add_body("circle", (0.5, 0.6), 0.1, density=1.0, velocity=np.zeros((1, 2)))


def test_placed_particles_of_strings_are_refused_by_name():
    with pytest.raises(ValueError, match=r"fluid_particles\[0\]\.x"):
        Scene(2, DX).add_fluid_particles([["a", "b"]], [[0.0, 0.0]])


def test_body_radius_beyond_float_range_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"^body\.radius=1e\+300"):
        _tank_scene().add_body("circle", (0.5, 0.5), 1e300, density=500.0)
    with pytest.raises(ValueError, match=r"^body\.mass="):
        _tank_scene().add_body("circle", (0.5, 0.5), 0.1, mass=1e-300)


def test_tiny_rho0_is_refused_naming_it():
    scene = _tank_scene(rho0=1e-300).add_fluid_box((0.0, 0.0), (0.3, 0.3))
    _refused(scene, "rho0=1e-300", "outside 1e-100 .. 1e+100")


def test_empty_scene_says_it_has_no_particles():
    _refused(Scene(2, DX), "no particles")
    x = np.zeros((0, 2))
    _refused(Scene(2, DX).add_fluid_particles(x, x), "no particles")
    given_c0 = Scene(2, DX, c0=10.0)
    assert given_c0.resolve().c0 == 10.0  # its parameters resolve, but it cannot run
    for attempt in (lambda: twinsph.Simulation(given_c0, backend="reference"),
                    lambda: estimate_scene(given_c0)):
        with pytest.raises(ValueError, match="no particles"):
            attempt()


def test_a_string_for_a_scene_says_to_use_the_cases():
    with pytest.raises(ValueError) as excinfo:
        require_scene("dam-break")
    assert "twinsph.cases.get('dam-break'" in str(excinfo.value)
    scene = Scene(2, DX)
    assert require_scene(scene) is scene


@pytest.mark.parametrize("t_end, max_steps, field", [("0.01", None, "t_end"),
                                                     (math.nan, None, "t_end"),
                                                     (-1.0, None, "t_end"),
                                                     (0.1, -5, "max_steps"),
                                                     (0.1, 2.5, "max_steps"),
                                                     (0.1, True, "max_steps")])
def test_run_settings_are_checked_by_name(t_end, max_steps, field):
    with pytest.raises(ValueError, match=f"^{field}="):
        check_run_settings(t_end, max_steps)
    assert check_run_settings(0.5, 3) == (0.5, 3)


# ------------------------------------------------------------------ hangs and scales
def _fake_sim(t: float = 0.0):
    return SimpleNamespace(t=t, particle_counts={"fluid": 0}, params=SimpleNamespace(
        gravity=(0.0, -9.81)), plan=SimpleNamespace(has_bodies=False))


@pytest.mark.parametrize("interval", [-1.0, 0.0, math.nan, "0.1", True])
def test_recorder_refuses_a_sample_interval_that_is_not_positive(interval):
    with pytest.raises(ValueError, match="^sample_interval="):
        Recorder(_fake_sim(), sample_interval=interval)


@pytest.mark.parametrize("interval", [1e-300, 1e-20])
def test_recorder_with_a_tiny_interval_does_not_hang(interval):
    def hang(signum, frame):
        raise TimeoutError("Recorder.sample looped for 5 s")

    previous = signal.signal(signal.SIGALRM, hang)
    signal.alarm(5)
    try:
        recorder = Recorder(_fake_sim(), sample_interval=interval)
        for t in (0.0, 0.25, 1.0):
            recorder.sample(_fake_sim(t))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert recorder.times == [0.0, 0.25, 1.0]
    assert recorder.next_time > 1.0


def test_recorder_sample_times_are_unchanged_for_ordinary_intervals():
    recorder = Recorder(_fake_sim(), sample_interval=0.1)
    recorder.sample(_fake_sim(0.0))
    assert recorder.next_time == 0.1
    recorder.sample(_fake_sim(0.35))
    assert recorder.next_time == 0.1 + 0.1 + 0.1 + 0.1


def test_an_output_interval_asking_for_too_many_snapshots_is_refused_by_name():
    with pytest.raises(ValueError) as excinfo:
        check_interval("output_interval", 1e-9, 1.0, MAX_SNAPSHOTS)
    assert "output_interval=1e-09" in str(excinfo.value) and "1e+09" in str(excinfo.value)
    assert check_interval("output_interval", 1e-3, 1.0, MAX_SNAPSHOTS) == 1e-3
    assert check_interval("output_interval", None, 1.0, MAX_SNAPSHOTS) is None


def test_a_spacing_larger_than_the_shapes_is_refused():
    scene = Scene(2, 3e16).add_tank((0.0, 0.0), (1.0, 1.0)).add_fluid_box((0.0, 0.0), (0.3, 0.3))
    _refused(scene, "tank[0]", "expected at least dx")
    scene = Scene(2, 3e16).add_fluid_box((0.0, 0.0), (0.3, 0.3))
    _refused(scene, "fluid_box[0]", "less than dx/2")


@pytest.mark.parametrize("params, field", [({"p_background": 1e300}, "p_background"),
                                           ({"gravity": (0.0, -1e300)}, "gravity"),
                                           ({"c0": 1e200}, "c0"),
                                           ({"u_ref": 1e200}, "u_ref")])
def test_scales_beyond_the_physical_are_refused_naming_the_field(params, field):
    scene = _tank_scene(**params).add_fluid_box((0.0, 0.0), (0.3, 0.3))
    message = _refused(scene, "outside 1e-100 .. 1e+100")
    assert message.startswith(field), message


def test_estimate_of_strong_gravity_and_viscosity_gives_the_steps():
    box = ((0.0, 0.0), (0.3, 0.3))
    h = 1.5 * DX
    viscous = estimate_scene(_tank_scene(nu=1e6).add_fluid_box(*box), t_end=1.0)
    assert viscous["dt_limit"] == "viscosity"
    assert viscous["dt"] == pytest.approx(0.125 * h**2 / 1e6)
    assert viscous["steps"] == math.ceil(1.0 / viscous["dt"])
    strong = estimate_scene(_tank_scene(gravity=(0.0, -1e12)).add_fluid_box(*box), t_end=1.0)
    c0 = 10.0 * math.sqrt(2.0 * 1e12 * 0.3)
    speed = math.sqrt(2.0 * 1e12 * 0.3)
    assert strong["dt"] == pytest.approx(0.2 * h / (c0 + speed))
    assert strong["steps"] > 1e8


@pytest.mark.parametrize("boundary", ["adami", "repulsive"])
def test_estimate_of_a_tall_tank_allocates_nothing(boundary):
    scene = Scene(2, DX, boundary=boundary).add_tank((0.0, 0.0), (1.0, 1e6))
    scene.add_fluid_box((0.0, 0.0), (0.3, 0.3))
    tracemalloc.start()
    estimate = estimate_scene(scene, t_end=1.0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    if boundary == "repulsive":
        # two side walls of (1e6 m + dx) / dx + 1 particles each, the floor of (1 + 2 dx) /
        # dx + 1
        assert estimate["wall"] == 2 * (round(1e6 / DX) + 2) + 23
    else:  # two side walls three layers deep, 1e6 m / dx rows each, and the floor's corners
        assert estimate["wall"] == pytest.approx(2 * 3 * 1e6 / DX, rel=1e-4)
    assert estimate["fluid"] == 36
    assert peak < 20e6


@pytest.mark.parametrize("name, dim, params", [
    ("dam-break", 2, {}), ("dam-break", 2, {"boundary": "dbc"}), ("dam-break-body", 2, {}),
    ("water-entry", 2, {}), ("hydrostatic", 3, {"boundary": "dbc"}), ("taylor-green", 2, {}),
    ("water-entry", 3, {"dx": 0.02}),
    ("dam-break-body", 3, {"dx": 0.03, "body_size": (0.12, 0.12)}),
])
def test_estimated_counts_are_those_of_the_particles_built(name, dim, params):
    scene = twinsph.cases.get(name, dim=dim, **params)
    estimate = estimate_scene(scene)
    built = _counts(scene)
    assert {k: estimate[k] for k in built} == built
    assert estimate["particles"] == sum(built.values())


def test_estimated_dt_is_near_the_first_step_of_the_run():
    scene = twinsph.cases.get("dam-break", dim=2, dx=0.02)
    estimate = estimate_scene(scene, t_end=0.1)
    sim = twinsph.Simulation(scene, backend="reference")
    assert 0.5 < estimate["dt"] / sim.dt < 2.0


# ------------------------------------------------------------------ gravity off the y axis
def test_default_c0_uses_the_extent_along_gravity():
    # a column 0.4 m long in x and 0.2 m tall, falling along -x: H = 0.4 m, not 0.2 m
    scene = Scene(2, 0.01, gravity=(-9.81, 0.0)).add_fluid_box((0.0, 0.0), (0.4, 0.2))
    assert scene.resolve().c0 == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.4), rel=1e-12)
    assert round(scene.resolve().c0, 1) == 28.0


def test_default_c0_uses_the_extent_along_oblique_gravity():
    g = (3.0, -4.0)
    scene = Scene(2, 0.01, gravity=g).add_fluid_box((0.0, 0.0), (0.5, 0.3))
    height = (0.5 * 3.0 + 0.3 * 4.0) / 5.0  # the box's extent along g / |g|
    assert scene.resolve().c0 == pytest.approx(10 * math.sqrt(2 * 5.0 * height), rel=1e-12)


def test_hydrostatic_start_grades_the_density_along_gravity():
    scene = Scene(2, DX, gravity=(-9.81, 0.0)).add_fluid_box((0.0, 0.0), (0.5, 0.3),
                                                             hydrostatic=True)
    particles, _ = build_particles(scene, scene.resolve())
    x, rho = particles.x, particles.rho
    column = np.isclose(x[:, 1], x[0, 1])
    row = np.isclose(x[:, 0], x[0, 0])
    assert np.all(np.diff(rho[column][np.argsort(x[column, 0])]) < 0)  # densest at x = 0
    assert np.ptp(rho[row]) == 0.0  # the same along y


def test_hydrostatic_start_with_oblique_gravity_is_refused():
    scene = Scene(2, DX, gravity=(-5.0, -5.0)).add_fluid_box((0.0, 0.0), (0.3, 0.3),
                                                              hydrostatic=True)
    _refused(scene, "fluid_box[0].hydrostatic=True", "not along an axis")


@pytest.mark.parametrize("boundary", ["repulsive", "dbc"])
def test_tank_is_open_opposite_to_gravity(boundary):
    scene = Scene(2, DX, gravity=(-9.81, 0.0), boundary=boundary)
    scene.add_tank((0.0, 0.0), (1.0, 0.6)).add_fluid_box((0.0, 0.0), (0.3, 0.6), hydrostatic=True)
    particles, _ = build_particles(scene, scene.resolve())
    walls = particles.x[particles.kind == WALL]
    assert walls[:, 0].max() <= 1.0 + 1e-12  # no wall beyond the +x face: it is open
    assert walls[:, 1].max() > 0.6  # the +y face is walled
    assert walls[:, 0].min() < 0.0  # the -x face (the floor) is walled
    assert _counts(scene)["wall"] == estimate_scene(scene)["wall"]
    lo, hi = default_domain(particles, scene.resolve())
    assert hi[0] - 1.0 > 0.0 - lo[0]  # room for splashes above the open face


def test_tank_under_gravity_at_45_degrees_is_refused():
    scene = Scene(2, DX, gravity=(-7.0, -7.0)).add_tank((0.0, 0.0), (1.0, 1.0))
    _refused(scene, "gravity=(-7.0, -7.0)", "equal size")


def test_tank_under_slightly_tilted_gravity_stays_open_at_the_top():
    scene = Scene(2, DX, gravity=(1.0, -9.81), c0=10.0).add_tank((0.0, 0.0), (1.0, 1.0))
    particles, _ = build_particles(scene, scene.resolve())
    assert particles.x[particles.kind == WALL, 1].max() <= 1.0 + 1e-12


@pytest.mark.parametrize("name, value", [("dx", "0.02"), ("column_width", "0.5"),
                                         ("dx", 10**400)],
                         ids=["dx-string", "column_width-string", "dx-huge-int"])
def test_case_parameters_given_as_strings_are_refused(name, value):
    with pytest.raises(ValueError, match=f"^{name}="):
        twinsph.cases.get("dam-break", dim=2, **{name: value})
