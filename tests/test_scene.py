"""The scene model refuses bad input at once, naming the field and the value, and derives
its documented defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twinsph
from twinsph.scene import Scene


def _message(excinfo) -> str:
    return str(excinfo.value)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "dim, dx, params, field, value",
    [
        (2, 0.0, {}, "dx", "0"),
        (2, -0.1, {}, "dx", "-0.1"),
        (4, 0.1, {}, "dim", "4"),
        (2, 0.1, {"kernel": "gauss"}, "kernel", "'gauss'"),
        (2, 0.1, {"cfl": 2}, "cfl", "2"),
        (2, 0.1, {"alpha": -1}, "alpha", "-1"),
        (3, 0.1, {"gamma": 0.5}, "gamma", "0.5"),
        (2, 0.1, {"delta": 2}, "delta", "2"),
        (2, 0.1, {"periodic": (5,)}, "periodic", "(5,)"),
        (3, 0.1, {"viscosity": 1e-6}, "parameter", "'viscosity'"),
        (2, 0.1, {"cells_per_support": 4}, "cells_per_support", "4"),
        (2, 0.1, {"cells_per_support": 2.0}, "cells_per_support", "2.0"),
        (3, 0.1, {"cells_per_support": True}, "cells_per_support", "True"),
    ],
)
def test_bad_scene_arguments_raise_naming_field_and_value(dim, dx, params, field, value):
    with pytest.raises(ValueError) as excinfo:
        Scene(dim, dx, **params)
    message = _message(excinfo)
    assert field in message
    assert value in message


@pytest.mark.parametrize(
    "name, value, field, shown",
    [
        ("cfl", 2, "cfl", "2"),
        ("alpha", -1, "alpha", "-1"),
        ("gamma", 0.5, "gamma", "0.5"),
        ("delta", 2, "delta", "2"),
        ("kernel", "gauss", "kernel", "'gauss'"),
        ("periodic", (5,), "periodic", "(5,)"),
        ("nu_t", 1.0, "parameter", "'nu_t'"),
        ("cells_per_support", 0, "cells_per_support", "0"),
    ],
)
def test_setting_a_bad_parameter_raises_at_once(name, value, field, shown):
    scene = Scene(2, 0.01)
    with pytest.raises(ValueError) as excinfo:
        scene.set(name, value)
    message = _message(excinfo)
    assert field in message
    assert shown in message


def test_tank_with_hi_not_above_lo_is_refused():
    with pytest.raises(ValueError) as excinfo:
        Scene(2, 0.01).add_tank((0.0, 0.0), (1.0, -0.5))
    message = _message(excinfo)
    assert "tank.hi[1]" in message
    assert "-0.5" in message
    with pytest.raises(ValueError, match=r"tank\.hi\[0\]"):
        Scene(3, 0.01).add_tank((0.0, 0.0, 0.0), (0.0, 1.0, 1.0))


def test_body_with_both_density_and_mass_is_refused():
    with pytest.raises(ValueError) as excinfo:
        Scene(2, 0.01).add_body("circle", (0.0, 0.0), 0.1, density=500.0, mass=3.0)
    message = _message(excinfo)
    assert "density" in message and "mass" in message
    assert "500.0" in message and "3.0" in message


def test_body_with_neither_density_nor_mass_is_refused():
    with pytest.raises(ValueError) as excinfo:
        Scene(3, 0.01).add_body("box", (0.0, 0.0, 0.0), (0.1, 0.2, 0.3))
    message = _message(excinfo)
    assert "density" in message and "mass" in message
    assert "None" in message


def test_sphere_in_a_2d_scene_is_refused():
    with pytest.raises(ValueError) as excinfo:
        Scene(2, 0.01).add_body("sphere", (0.0, 0.0), 0.1, density=500.0)
    message = _message(excinfo)
    assert "body.shape" in message
    assert "'sphere'" in message


def test_scene_without_gravity_u_ref_or_c0_cannot_resolve_c0():
    scene = Scene(2, 0.01, gravity=(0.0, 0.0)).add_fluid_box((0.0, 0.0), (0.5, 0.3))
    with pytest.raises(ValueError) as excinfo:
        scene.resolve()
    assert "c0" in _message(excinfo)


def test_periodic_axes_without_domain_bounds_are_refused():
    scene = Scene(2, 0.01, periodic=(0,), c0=10.0).add_fluid_box((0.0, 0.0), (0.5, 0.3))
    with pytest.raises(ValueError) as excinfo:
        scene.resolve()
    assert "domain" in _message(excinfo)


def test_periodic_domain_shorter_than_three_supports_is_refused():
    # support 2h = 2 x 1.5 x 0.01 = 0.03 m: a periodic length of 0.05 m holds fewer than 3
    scene = Scene(2, 0.01, periodic=(0,), domain=((0.0, 0.0), (0.05, 1.0)))
    scene.add_fluid_box((0.0, 0.0), (0.05, 0.5))
    with pytest.raises(ValueError) as excinfo:
        twinsph.Simulation(scene, backend="reference")
    message = _message(excinfo)
    assert "periodic axis 0" in message
    assert "0.05" in message


def test_periodic_domain_of_three_supports_is_accepted():
    scene = Scene(
        2, 0.01, periodic=(0, 1), c0=10.0, gravity=(0.0, 0.0), domain=((0.0, 0.0), (0.09, 0.09))
    )
    scene.add_fluid_box((0.0, 0.0), (0.09, 0.09))
    sim = twinsph.Simulation(scene, backend="reference")
    assert sim.particle_counts["fluid"] == 81


def test_periodic_domain_of_five_cells_of_h_is_accepted_with_cells_per_support_2():
    # 0.08 m = 2.7 supports of 0.03 m: refused on cells of 2h, five cells of h suffice
    domain = ((0.0, 0.0), (0.08, 0.08))
    for cells, accepted in ((1, False), (2, True)):
        scene = Scene(2, 0.01, periodic=(0, 1), c0=10.0, gravity=(0.0, 0.0), domain=domain,
                      cells_per_support=cells)
        scene.add_fluid_box((0.0, 0.0), (0.08, 0.08))
        if accepted:
            sim = twinsph.Simulation(scene, backend="reference")
            assert tuple(sim.backend.grid.shape) == (5, 5)
        else:
            with pytest.raises(ValueError, match="periodic axis 0"):
                twinsph.Simulation(scene, backend="reference")


def test_particle_outside_the_given_domain_is_refused_naming_it():
    x = np.array([[0.5, 0.5], [0.2, 0.2], [0.3, 0.3], [1.2, 0.5], [0.4, 0.4]])
    scene = Scene(2, 0.01, domain=((0.0, 0.0), (1.0, 1.0)))
    scene.add_fluid_particles(x, np.zeros_like(x))
    with pytest.raises(ValueError) as excinfo:
        twinsph.Simulation(scene, backend="reference")
    message = _message(excinfo)
    assert "particle 3" in message
    assert "1.2" in message
    assert "domain" in message


# ------------------------------------------------------------------ derived defaults
@pytest.mark.parametrize("gravity", [None, (0.0, -2.0), (1.0, -3.0)])
def test_c0_defaults_to_ten_times_the_dam_break_speed_of_the_column(gravity):
    width, height = 0.5, 0.3
    scene = Scene(2, 0.01) if gravity is None else Scene(2, 0.01, gravity=gravity)
    scene.add_fluid_box((0.1, 0.05), (0.1 + width, 0.05 + height))
    g = 9.81 if gravity is None else math.hypot(*gravity)
    if gravity is not None:  # H is the column's extent along the gravity vector
        height = (width * abs(gravity[0]) + height * abs(gravity[1])) / g
    params = scene.resolve()
    assert params.c0 == pytest.approx(10.0 * math.sqrt(2.0 * g * height), rel=1e-12)
    assert "c0" in params.derived


def test_c0_defaults_to_ten_times_u_ref_when_that_is_faster():
    scene = Scene(3, 0.01, u_ref=4.0).add_fluid_box((0.0, 0.0, 0.0), (0.2, 0.1, 0.2))
    assert scene.resolve().c0 == pytest.approx(40.0, rel=1e-12)


def test_given_c0_is_kept():
    scene = Scene(2, 0.01, c0=17.0).add_fluid_box((0.0, 0.0), (0.5, 0.3))
    params = scene.resolve()
    assert params.c0 == 17.0
    assert "c0" not in params.derived


def test_alpha_defaults_to_zero_with_laminar_viscosity():
    with_nu = Scene(2, 0.01, nu=1e-6).add_fluid_box((0.0, 0.0), (0.5, 0.3)).resolve()
    without = Scene(2, 0.01).add_fluid_box((0.0, 0.0), (0.5, 0.3)).resolve()
    given = Scene(2, 0.01, nu=1e-6, alpha=0.05).add_fluid_box((0.0, 0.0), (0.5, 0.3)).resolve()
    assert with_nu.alpha == 0.0
    assert without.alpha == 0.02
    assert given.alpha == 0.05


@pytest.mark.parametrize("kernel, h_over_dx", [("wendland", 1.5), ("cubic", 1.3)])
def test_h_over_dx_defaults_per_kernel(kernel, h_over_dx):
    dx = 0.012
    params = Scene(2, dx, kernel=kernel).add_fluid_box((0.0, 0.0), (0.5, 0.3)).resolve()
    assert params.h_over_dx == h_over_dx
    assert params.h == pytest.approx(h_over_dx * dx, rel=1e-15)
    assert params.support == pytest.approx(2.0 * h_over_dx * dx, rel=1e-15)


def test_default_kernel_is_wendland_with_h_1_5_dx():
    params = Scene(3, 0.02).add_fluid_box((0.0, 0.0, 0.0), (0.2, 0.2, 0.2)).resolve()
    assert params.kernel == "wendland"
    assert params.h == pytest.approx(0.03, rel=1e-15)
