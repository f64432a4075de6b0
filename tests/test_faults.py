"""A run that goes wrong stops with the step, the time, the particle and the quantity
(planted faults on the reference backend)."""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.faults import DENSITY_OUT_OF_BAND, LEFT_DOMAIN, MOVED_TOO_FAR, NOT_FINITE


def _dam_break(**params) -> twinsph.Simulation:
    return twinsph.Simulation(cases.get("dam-break", dim=2, dx=0.146 / 8, **params),
                              backend="reference")


def _fault_of(sim: twinsph.Simulation) -> twinsph.SimulationFault:
    with pytest.raises(twinsph.SimulationFault) as caught:
        sim.run(1.0, progress=False)
    return caught.value


def test_nan_velocity_stops_the_run_naming_the_particle():
    sim = _dam_break()
    sim.backend.particles.v[7, 0] = np.nan
    fault = _fault_of(sim)
    # within the step the NaN reaches the neighbours; the first non-finite one is named
    particles, _ = sim.backend.state()
    named = fault.particle
    assert fault.code == NOT_FINITE and fault.step == 1
    state = np.r_[particles.x[named], particles.v[named], particles.rho[named]]
    assert not np.isfinite(state).all()
    assert f"particle {named}" in str(fault) and "NaN" in str(fault) and "step 1" in str(fault)


def test_density_out_of_band_stops_the_run():
    sim = _dam_break()
    sim.backend.particles.rho[11] = 1700.0
    fault = _fault_of(sim)
    assert fault.code == DENSITY_OUT_OF_BAND and fault.particle == 11
    assert "density" in str(fault)


def test_a_move_of_more_than_one_cell_names_the_lowest_such_particle():
    sim = _dam_break()
    sim.backend.particles.v[9] = (500.0, 0.0)
    sim.backend.particles.v[4] = (0.0, 500.0)
    fault = _fault_of(sim)
    assert fault.code == MOVED_TOO_FAR and fault.particle == 4
    assert f"t = {fault.time:.6g} s" in str(fault)


def test_leaving_the_domain_stops_or_is_dropped_and_counted():
    sim = _dam_break()
    top = sim.domain[1][1]
    sim.backend.particles.x[3, 1] = top - 1e-6
    sim.backend.particles.v[3] = (0.0, 5.0)
    fault = _fault_of(sim)
    assert fault.code == LEFT_DOMAIN and fault.particle == 3

    dropping = _dam_break(on_leave="drop")
    dropping.backend.particles.x[3, 1] = top - 1e-6
    dropping.backend.particles.v[3] = (0.0, 5.0)
    dropping.run(0.01, progress=False)
    assert dropping.backend.lost == 1
    assert dropping.backend.particles.kind[3] == 3  # LOST, takes no further part


def test_predictor_corrector_across_a_periodic_face_is_not_a_move_of_a_box_length():
    """A particle wrapped into the box at the predictor's half step has not moved a box
    length: the corrector measures the step's move from the step's start."""
    scene = cases.get("taylor-green", 2, dx=1 / 30, integrator="predictor-corrector")
    sim = twinsph.Simulation(scene, backend="reference")
    sim.run(0.1, progress=False)
    assert sim.t >= 0.1 and sim.steps > 50
