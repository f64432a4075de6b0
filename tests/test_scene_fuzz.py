"""A property of the scene API, tried on generated scenes (hypothesis, seeded and bounded):
every scene either is refused with a ValueError naming a field, or runs a few steps to a
finite state with the particle counts its estimate gave, or stops with a SimulationFault
naming the step and the particle. Nothing else: no other exception, no hang, no NaN.

The scenes are tiny (tens to hundreds of particles, 3 steps on the reference backend), with
shapes on and off a 0.05 m grid, so that flush faces, shared faces, overlaps and gaps all
come up, and with scheme parameters that are valid, invalid or of the wrong type.
"""

from __future__ import annotations

import math
import re

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import twinsph
from twinsph.particles import LOST
from twinsph.scene import PARAMETER_DOCS, Scene, estimate_scene

#: Every name a ValueError of the scene API may give as its field.
FIELDS = (*PARAMETER_DOCS, "dx", "dim", "parameter", "scene", "fluid_box", "fluid_particles",
          "tank", "body", "t_end", "max_steps")
FIELD_FIRST = re.compile(r"^[a-z_0-9]+(\[\d+\])?(\.[a-z_]+)?(\[\d+\])?(/[a-z_]+)?=")

GRID = 0.05
coordinate = st.one_of(st.integers(-6, 26).map(lambda k: k * GRID),
                       st.floats(-0.3, 1.3, allow_nan=False))
length = st.one_of(st.integers(1, 12).map(lambda k: k * GRID), st.floats(0.005, 0.6))
BAD = ("0.1", None, True, math.nan, math.inf, -1.0, (0.1,), np.zeros(3))

#: name: (valid values, invalid ones)
PARAMETERS = {
    "rho0": (st.sampled_from([1000.0, 1.0]), (1e-300, 1e300, *BAD)),
    "c0": (st.one_of(st.none(), st.floats(5.0, 60.0)), BAD),
    "alpha": (st.floats(0.0, 0.3), BAD),
    "nu": (st.sampled_from([0.0, 1e-6, 1e-3]), BAD),
    "gravity": (st.sampled_from([(0.0, -9.81), (-9.81, 0.0), (3.0, -4.0), (0.0, 0.0),
                                 (0.0, 9.81)]), ((-7.0, -7.0), *BAD)),
    "kernel": (st.sampled_from(["wendland", "cubic"]), ("gauss", 1)),
    "integrator": (st.sampled_from(["verlet", "predictor-corrector", "verlet-dualsphysics"]),
                   ("euler",)),
    "boundary": (st.sampled_from(["repulsive", "dbc"]), ("ghost",)),
    "density_method": (st.sampled_from(["continuity", "summation"]), ("sum",)),
    "delta": (st.floats(0.0, 0.2), BAD),
    "cfl": (st.floats(0.05, 0.3), BAD),
    "shifting": (st.booleans(), ("no", 1)),
    "u_ref": (st.sampled_from([0.0, 1.0, 3.0]), BAD),
    "periodic": (st.sampled_from([(), (0,)]), (True, 0.5)),
    "on_leave": (st.sampled_from(["stop", "drop"]), ("keep",)),
    "p_background": (st.sampled_from([0.0, 100.0]), (1e300, *BAD)),
    "h_over_dx": (st.floats(1.2, 2.0), BAD),
    "cells_per_support": (st.sampled_from([1, 2, 3]), (4, 2.0)),
    "table_skin": (st.sampled_from([0.0, 0.2]), (1.0,)),
    "damping_time": (st.sampled_from([0.0, 0.01]), BAD),
}


@st.composite
def scenes(draw):
    """(dim, dx, parameters, [shape calls]) of a generated scene: three in ten with invalid
    values mixed in, the rest with valid values only (their shapes may still conflict)."""
    broken = draw(st.integers(0, 9)) < 3

    def pick(good, bad=()):
        return draw(st.one_of(good, st.sampled_from(bad)) if broken and bad else good)

    dim = draw(st.sampled_from([2, 2, 2, 3]))
    dx = pick(st.one_of(st.sampled_from([0.05, 0.1]), st.floats(0.04, 0.12)), (0.0, "0.05", 3e16))
    names = draw(st.lists(st.sampled_from(sorted(PARAMETERS)), unique=True, max_size=3))
    params = {name: pick(*PARAMETERS[name]) for name in names}
    if dim == 3 and isinstance(params.get("gravity"), tuple) and len(params["gravity"]) == 2:
        params["gravity"] = (*params["gravity"], 0.0)
    depth = (0.0, 0.3)  # the z extent of every 3D shape

    def point():
        xy = [draw(coordinate) for _ in range(2)]
        return tuple(xy + ([draw(st.sampled_from(depth))] if dim == 3 else []))

    calls = []
    for _ in range(draw(st.integers(0, 2) if dim == 2 else st.integers(0, 1))):
        lo = (0.0,) * dim if draw(st.booleans()) else point()
        size = [draw(st.sampled_from([0.4, 0.6, 1.0, 1.2])) for _ in range(2)]
        hi = tuple(a + b for a, b in zip(lo[:2], size, strict=True)) + ((0.3,) if dim == 3 else ())
        calls.append(("add_tank", (lo, hi), {}))
    for _ in range(draw(st.integers(0, 2))):
        lo = point()
        hi = tuple(a + pick(length, (0.0, -0.1)) for a in lo[:2]) + ((0.3,) if dim == 3 else ())
        if dim == 3:
            lo = (*lo[:2], 0.0)
        kwargs = {"hydrostatic": pick(st.booleans(), ("False", 1))}
        if draw(st.booleans()):
            kwargs["velocity"] = pick(st.sampled_from([np.array([0.5, 0.0, 0.0][:dim]),
                                                       (0.0,) * dim]), (np.zeros(dim + 1),))
        calls.append(("add_fluid_box", (lo, hi), kwargs))
    if draw(st.integers(0, 4)) == 0:
        count = draw(st.integers(1, 6))
        x = np.array([point() for _ in range(count)])
        if count > 1 and draw(st.booleans()):
            x[-1] = x[0]  # two coincident particles
        calls.append(("add_fluid_particles", (x, np.zeros_like(x)), {}))
    for _ in range(draw(st.integers(0, 1))):
        shape = draw(st.sampled_from(["circle", "rectangle"] if dim == 2 else ["sphere", "box"]))
        if shape in ("circle", "sphere"):
            size = pick(st.sampled_from([0.1, 0.15]), (1e300, -0.1))
        else:
            size = tuple(draw(st.sampled_from([0.1, 0.2])) for _ in range(dim))
        centre = point()
        if dim == 3:
            centre = (*centre[:2], 0.15)
        kwargs = {"density": pick(st.sampled_from([500.0, 1000.0, 2000.0]), (1e-300, "1")),
                  "fixed": pick(st.booleans(), ("no",))}
        calls.append(("add_body", (shape, centre, size), kwargs))
    return dim, dx, params, calls


def _names_a_field(message: str) -> bool:
    return bool(FIELD_FIRST.match(message)) or any(f in message for f in FIELDS)


@settings(max_examples=400, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(scenes())
def test_a_generated_scene_is_refused_by_name_or_runs_finite_or_faults_by_name(spec):
    dim, dx, params, calls = spec
    try:
        scene = Scene(dim, dx, **params)
        for method, args, kwargs in calls:
            getattr(scene, method)(*args, **kwargs)
        estimate = estimate_scene(scene, t_end=0.01)
        sim = twinsph.Simulation(scene, backend="reference")
        assert {k: sim.particle_counts[k] for k in ("fluid", "wall", "body")} == {
            k: estimate[k] for k in ("fluid", "wall", "body")}
        sim.run(0.01, progress=False, max_steps=3)
    except ValueError as error:
        assert _names_a_field(str(error)), f"a ValueError that names no field: {error}"
        event("refused: " + str(error).split("=")[0])
        return
    except twinsph.SimulationFault as fault:
        assert f"step {fault.step}" in str(fault) and f"particle {fault.particle}" in str(fault)
        event("fault: " + fault.quantity)
        return
    event("ran")
    particles, _ = sim.backend.state()
    live = particles.kind != LOST
    for name in ("x", "v", "rho"):
        assert np.isfinite(getattr(particles, name)[live]).all(), name
    assert sim.steps >= 1 or sim.t >= 0.01
