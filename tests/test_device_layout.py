"""The GPU state's layout and its memory estimate (gpu/state.py), on the CPU: which arrays
follow the sort, and how many bytes a particle costs by the estimate."""

from __future__ import annotations

import numpy as np
import pytest

from twinsph.gpu.state import (
    BYTES_PER_CELL,
    GATHERED,
    RECOMPUTED,
    bytes_per_particle,
    estimate_device_bytes,
    particle_fields,
)

#: The rates an evaluation writes for every particle after each sort: one buffer each.
RATES = {"drho", "acc", "visc_max", "n_fluid_neighbours", "contact_acc", "shift"}


@pytest.mark.parametrize("integrator", ["verlet", "predictor-corrector", "verlet-dualsphysics"])
def test_only_the_rates_escape_the_gather(integrator):
    fields = particle_fields(3, np.float32, has_frames=True, has_bodies=True,
                             integrator=integrator, shifting=True)
    storage = {f.name: f.storage for f in fields}
    assert {name for name, s in storage.items() if s == RECOMPUTED} == RATES
    # p is read out for every particle, and walls', bodies' and dropped particles' p is
    # never recomputed; the step's start values are state, not rates
    for name in ("x", "v", "rho", "p", "m", "kind", "original_id", "cell_of", "body_id"):
        assert storage[name] == GATHERED, name
    for name in ("x_start", "v_start", "rho_start"):
        if name in storage:
            assert storage[name] == GATHERED, name


# The dam break (walls, no body, velocity Verlet), bytes per particle: gathered arrays twice,
# recomputed ones once, then the sort's 52 and the summed density. 3D float32: gathered
# x, v 24 + rho, p, m 12 + kind 1 + original_id, cell_of 8 + normal, tangent1, tangent2 36,
# spacing 8, curved 1 = 90, twice = 180; drho, acc, visc_max, n_fluid_neighbours 24; 52 + 4.
@pytest.mark.parametrize("dim,real,expected", [
    (2, np.float32, 200), (2, np.float64, 324), (3, np.float32, 260), (3, np.float64, 444),
])
def test_dam_break_bytes_per_particle(dim, real, expected):
    fields = particle_fields(dim, real, has_frames=True, has_bodies=False,
                             integrator="verlet", shifting=False)
    assert bytes_per_particle(fields, real) == expected
    n, cells = 10**6, 123_456
    needed = expected * n + BYTES_PER_CELL * cells
    assert estimate_device_bytes(n, cells, fields, np.dtype(real)) == int(1.1 * needed) + 2**26
