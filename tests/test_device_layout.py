"""The GPU state's layout and its memory estimate (gpu/state.py), on the CPU: which arrays
follow the sort, which live in the boundary frame table, and how many bytes a particle
costs by the estimate."""

from __future__ import annotations

import numpy as np
import pytest

from twinsph.geometry import build_particles
from twinsph.gpu.state import (
    BYTES_PER_CELL,
    FRAME,
    GATHERED,
    RECOMPUTED,
    boundary_rows,
    bytes_per_boundary_particle,
    bytes_per_particle,
    estimate_device_bytes,
    host_column,
    particle_fields,
)
from twinsph.particles import FLUID

#: The rates an evaluation writes for every particle after each sort: one buffer each.
RATES = {"drho", "acc", "visc_max", "n_fluid_neighbours", "contact_acc", "shift"}
#: The surface frames, one row per wall or body particle.
FRAMES = {"normal", "tangent1", "tangent2", "spacing", "curved"}


@pytest.mark.parametrize("integrator", ["verlet", "predictor-corrector", "verlet-dualsphysics"])
def test_only_the_rates_and_frames_escape_the_gather(integrator):
    fields = particle_fields(3, np.float32, has_frames=True, has_bodies=True,
                             integrator=integrator, shifting=True)
    storage = {f.name: f.storage for f in fields}
    assert {name for name, s in storage.items() if s == RECOMPUTED} == RATES
    assert {name for name, s in storage.items() if s == FRAME} == FRAMES
    # p is read out for every particle, and walls', bodies' and dropped particles' p is
    # never recomputed; the step's start values are state, not rates
    for name in ("x", "v", "rho", "p", "m", "kind", "original_id", "cell_of", "body_id",
                 "frame_id"):
        assert storage[name] == GATHERED, name
    for name in ("x_start", "v_start", "rho_start"):
        if name in storage:
            assert storage[name] == GATHERED, name


def test_no_frames_without_walls_or_bodies():
    fields = particle_fields(2, np.float32, has_frames=False, has_bodies=False,
                             integrator="verlet", shifting=True)
    assert not {f.name for f in fields} & (FRAMES | {"frame_id"})
    assert bytes_per_boundary_particle(fields) == 0


def test_frame_ids_number_the_walls_and_bodies_in_scene_order():
    from twinsph import cases

    scene = cases.get("dam-break-body", 2, dx=0.0146)
    particles, _ = build_particles(scene, scene.resolve())
    ids = host_column(particles, "frame_id", particles.n, particles.dim)
    rows = boundary_rows(particles.kind)
    assert np.array_equal(ids[rows], np.arange(len(rows)))
    assert np.all(ids[particles.kind == FLUID] == -1)
    assert len(rows) == particles.n - particles.count(FLUID)
    # what the frame table drops, the fluid's frames, is zero (a read-out's fluid rows)
    for name in FRAMES:
        assert not np.any(getattr(particles, name)[particles.kind == FLUID]), name


# The dam break (walls, no body, velocity Verlet), bytes per particle: gathered arrays twice,
# recomputed ones once, then the sort's 52 and the summed density. 3D float32: gathered
# x, v 24 + rho, p, m 12 + kind 1 + original_id, cell_of, frame_id 12 = 49, twice = 98;
# drho, acc, visc_max, n_fluid_neighbours 24; 52 + 4. Each wall particle adds its frame row
# once: normal, tangent1, tangent2 36 + spacing 8 + curved 1 = 45.
@pytest.mark.parametrize("dim,real,per_particle,per_boundary", [
    (2, np.float32, 158, 25), (2, np.float64, 234, 49),
    (3, np.float32, 178, 45), (3, np.float64, 274, 89),
])
def test_dam_break_bytes_per_particle(dim, real, per_particle, per_boundary):
    fields = particle_fields(dim, real, has_frames=True, has_bodies=False,
                             integrator="verlet", shifting=False)
    assert bytes_per_particle(fields, real) == per_particle
    assert bytes_per_boundary_particle(fields) == per_boundary
    n, n_boundary, cells = 10**6, 54_321, 123_456
    needed = per_particle * n + per_boundary * n_boundary + BYTES_PER_CELL * cells
    assert (estimate_device_bytes(n, n_boundary, cells, fields, np.dtype(real))
            == int(1.1 * needed) + 2**26)
