"""The gauges of a GPU run are computed on the card, from the resident arrays as they lie
(sorted order, the working precision), and read what the same functions read from the host
copy of that state (`twinsph.gauges`: one source for NumPy and CuPy). Needs CuPy and a CUDA
device (marked `gpu`; skipped elsewhere)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cupy")

from twinsph import Simulation, cases  # noqa: E402
from twinsph.backends import gpu_available  # noqa: E402
from twinsph.gauges import GaugeParticles  # noqa: E402

_OK, _DETAIL = gpu_available()
pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not _OK, reason=f"needs a CUDA device: {_DETAIL}"),
]

#: The device's sums over the same particles in another order: within this, relative.
GAUGE_RTOL = 1e-12
BOX = "dam-break-box"


@pytest.mark.parametrize("precision", ["float64", "float32"])
# 3D: ~6 min a precision on the host emulation (CI's), seconds on a card
@pytest.mark.parametrize("dim", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_gauges_on_the_card_read_what_the_host_copy_reads(dim, precision):
    """The SPHERIC dam break on a box at its coarsest spacing (4 across the box), run until
    the wave has struck the box (0.45 s): the eight probes, the four heights (in 3D at (x, z)
    points) and the kinetic energy from the device arrays equal those from the host copy of
    the state, NaN (a dry probe) where it is NaN; half the probes or more are wet by then, and
    every height gauge but H1's, behind the box."""
    dx = 0.161 / 4
    scene = cases.get(BOX, dim, dx=dx)
    gauges = cases.gauges(BOX, dim, dx=dx)
    sim = Simulation(scene, backend="gpu", precision=precision)
    sim.run(0.45, progress=False)
    resident = sim.backend.gauge_particles()
    assert resident.x is sim.backend.particles.x  # the resident array itself, not a copy
    host, _ = sim.backend.state()
    copied = GaugeParticles(host.x, host.v, host.p, host.rho, host.m, host.kind)
    on_card = np.asarray(gauges.sample(sim.t, resident, sim.params, sim.backend.lost))
    on_host = np.asarray(gauges.sample(sim.t, copied, sim.params, sim.backend.lost))
    np.testing.assert_array_equal(np.isnan(on_card), np.isnan(on_host))
    np.testing.assert_allclose(on_card, on_host, rtol=GAUGE_RTOL, atol=0, equal_nan=True)
    probes = on_card[3:11]
    assert np.isfinite(probes).sum() >= 4, probes
    assert np.all(np.isfinite(on_card[12:])), on_card[11:]  # H2-H4; H1, behind the box, dry
