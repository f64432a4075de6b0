"""The GPU free-surface stage (gpu/surface.cu) flags what the reference stage flags: exactly
the outer layers of a box of fluid, and the same particles of a moving dam break (equal in
float64, nearly all in float32). Needs CuPy and a CUDA device (marked `gpu`)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cupy")

import twinsph  # noqa: E402
from twinsph import Scene, Simulation, cases  # noqa: E402
from twinsph.backends import gpu_available  # noqa: E402
from twinsph.reference.surface import surface_of_positions  # noqa: E402

_OK, _DETAIL = gpu_available()
pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not _OK, reason=f"needs a CUDA device: {_DETAIL}"),
]

#: float32 positions and sums may tip a borderline particle either way: at most this share
#: of the fluid may differ from the reference on the same positions.
FLOAT32_MISMATCH = 0.01


def gpu_flags(sim: Simulation) -> np.ndarray:
    from twinsph.gpu.surface import find_surface

    return find_surface(sim.backend)


def reference_flags_of(sim: Simulation) -> np.ndarray:
    """The reference stage on the GPU run's current positions (scene order, float64)."""
    particles, _ = sim.backend.state()
    p = sim.params
    return surface_of_positions(particles.x, particles.kind, p.dx, p.h, p.kernel, sim.domain,
                                p.periodic)


def outer_layer(counts) -> np.ndarray:
    index = np.stack([a.ravel() for a in np.meshgrid(*[np.arange(c) for c in counts],
                                                      indexing="ij")], axis=1)
    return np.any((index == 0) | (index == np.asarray(counts) - 1), axis=1)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("counts", [(20, 12), (9, 8, 7)], ids=["2d", "3d"])
def test_gpu_box_of_fluid_has_exactly_its_outer_layer_on_the_surface(counts, precision):
    dx = 0.01
    scene = Scene(dim=len(counts), dx=dx)
    scene.add_fluid_box(tuple(0.0 for _ in counts), tuple(c * dx for c in counts))
    scene.set("gravity", tuple(0.0 for _ in counts))
    scene.set("c0", 10.0)
    sim = Simulation(scene, backend="gpu", precision=precision)
    flags = gpu_flags(sim)
    assert np.array_equal(flags == 1, outer_layer(counts))


@pytest.mark.parametrize("dim", [2, 3])
def test_gpu_flags_equal_the_reference_on_a_moving_dam_break_float64(dim):
    sim = Simulation(cases.get("dam-break-body", dim=dim, dx=0.018), backend="gpu",
                     precision="float64")
    sim.run(1e9, max_steps=300, progress=False)
    flags, expected = gpu_flags(sim), reference_flags_of(sim)
    assert expected.sum() > 10
    assert np.array_equal(flags, expected), np.flatnonzero(flags != expected)[:20]


def test_gpu_flags_nearly_equal_the_reference_on_a_moving_dam_break_float32():
    sim = Simulation(cases.get("dam-break", dim=2, dx=0.01), backend="gpu",
                     precision="float32")
    sim.run(1e9, max_steps=300, progress=False)
    flags, expected = gpu_flags(sim), reference_flags_of(sim)
    fluid = sim.backend.state()[0].kind == 0
    assert (flags[fluid] != expected[fluid]).mean() <= FLOAT32_MISMATCH
    assert not flags[~fluid].any()


def test_gpu_run_stores_its_surface_flags_in_the_snapshots(tmp_path):
    scene = cases.get("dam-break", dim=2, dx=0.02)
    twinsph.simulate(scene, backend="gpu", precision="float64", t_end=0.1, out=tmp_path,
                     progress=False, output_interval=0.05, surface=True)
    sim = Simulation(scene, backend="reference")
    p = sim.params
    for npz in sorted((tmp_path / "snapshots").glob("snap_*.npz")):
        with np.load(npz) as snap:
            expected = surface_of_positions(snap["x"], snap["kind"], p.dx, p.h, p.kernel,
                                            sim.domain)
            assert np.array_equal(snap["surface"], expected), npz.name
