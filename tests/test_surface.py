"""The free-surface stage (reference): Marrone et al. (2010) flags exactly the outer layers
of a box of fluid, the top of water in a tank and nothing against walls or in periodic
fluid; flags stored by a run equal those computed again from the snapshot positions."""

from __future__ import annotations

import numpy as np
import pytest

import twinsph
from twinsph import Scene, cases
from twinsph.driver import Simulation
from twinsph.particles import FLUID
from twinsph.reference.surface import surface_of_backend, surface_of_positions


def lattice_box(counts, dx):
    """Cell-centred lattice of counts[k] particles per axis, spacing dx, and the mask of its
    outer layer (first or last index on some axis)."""
    index = np.stack([a.ravel() for a in np.meshgrid(*[np.arange(c) for c in counts],
                                                      indexing="ij")], axis=1)
    x = (index + 0.5) * dx
    outer = np.any((index == 0) | (index == np.asarray(counts) - 1), axis=1)
    return x, outer


def flags_of(x, dx, h_over_dx=1.5, kernel="wendland"):
    dim = x.shape[1]
    domain = (np.full(dim, -0.1), np.full(dim, 0.5))
    return surface_of_positions(x, np.zeros(len(x), np.int8), dx, h_over_dx * dx, kernel,
                                domain)


@pytest.mark.parametrize("counts", [(20, 12), (9, 8, 7)], ids=["2d", "3d"])
@pytest.mark.parametrize(("kernel", "h_over_dx"), [("wendland", 1.5), ("cubic", 1.3),
                                                   ("wendland", 2.0)])
def test_box_of_fluid_has_exactly_its_outer_layer_on_the_surface(counts, kernel, h_over_dx):
    x, outer = lattice_box(counts, 0.01)
    flags = flags_of(x, 0.01, h_over_dx, kernel)
    assert np.array_equal(flags == 1, outer)


def test_box_of_fluid_with_disordered_positions_still_has_exactly_its_outer_layer():
    x, outer = lattice_box((16, 10), 0.01)
    x = x + np.random.default_rng(3).uniform(-0.1, 0.1, x.shape) * 0.01
    assert np.array_equal(flags_of(x, 0.01) == 1, outer)


def test_box_scene_on_the_reference_backend_flags_its_outer_layer():
    scene = Scene(dim=2, dx=0.01)
    scene.add_fluid_box((0.0, 0.0), (0.14, 0.09))
    scene.set("gravity", (0.0, 0.0))
    scene.set("c0", 10.0)
    sim = Simulation(scene, backend="reference")
    flags = surface_of_backend(sim.backend)
    _, outer = lattice_box((14, 9), 0.01)
    assert np.array_equal(flags == 1, outer)


def test_water_in_a_tank_is_surface_only_on_top():
    sim = Simulation(cases.get("hydrostatic", dim=2, dx=0.05), backend="reference")
    pt = sim.backend.particles
    flags = surface_of_backend(sim.backend)
    fluid = pt.kind == FLUID
    assert not flags[~fluid].any()  # walls are never surface
    y = pt.x[fluid, 1]
    top = np.isclose(y, y.max())
    assert flags[fluid][~top].sum() == 0  # nothing against the floor or the walls
    assert flags[fluid][top].sum() >= top.sum() - 2  # the top row (a wall may cover its ends)


def test_periodic_fluid_has_no_surface():
    sim = Simulation(cases.get("taylor-green", dim=2, dx=0.05), backend="reference")
    assert surface_of_backend(sim.backend).sum() == 0


def test_lone_particles_are_surface():
    x = np.array([[0.1, 0.1], [0.3, 0.3], [0.3 + 0.01, 0.3]])
    assert flags_of(x, 0.01).tolist() == [1, 1, 1]


def test_flags_stored_by_a_run_equal_flags_from_the_snapshot_positions(tmp_path):
    scene = cases.get("dam-break", dim=2, dx=0.02)
    result = twinsph.simulate(scene, backend="reference", t_end=0.15, out=tmp_path,
                              progress=False, output_interval=0.05, surface=True)
    params = result.params
    with np.load(tmp_path / "snapshots" / "snap_00003.npz") as snap:
        stored = snap["surface"]
        again = surface_of_positions(snap["x"], snap["kind"], params.dx, params.h,
                                     params.kernel, Simulation(scene, "reference").domain)
    assert stored.sum() > 5
    assert np.array_equal(stored, again)


def test_bad_positions_are_refused_naming_the_shapes():
    with pytest.raises(ValueError, match=r"x of shape \(4,\)"):
        surface_of_positions(np.zeros(4), np.zeros(4, np.int8), 0.01, 0.015, "wendland",
                             ((0, 0), (1, 1)))
    with pytest.raises(ValueError, match="kernel='gauss'"):
        surface_of_positions(np.zeros((4, 2)), np.zeros(4, np.int8), 0.01, 0.015, "gauss",
                             ((0, 0), (1, 1)))
