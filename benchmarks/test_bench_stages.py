"""pytest-benchmark benchmarks of every stage, both backends, several sizes.

    python -m pytest benchmarks/ --benchmark-only                      # the CPU: reference
    python -m pytest benchmarks/ --benchmark-only --benchmark-max-time=0.25 \
        --benchmark-json=stages.json                                   # the device: both

The GPU cases skip, with CuPy's reason, where there is no CUDA device. Each benchmark calls
one stage of a dam break (build_table, compute_density_pressure, compute_force, advect)
or of the dam break with a movable box (move_body) through the backend's stage interface,
as a step calls it: compute_density_pressure with dt/2, advect and move_body in their kick
phase with the scene's dt. A GPU stage only enqueues kernels, so the timed function
synchronises the device after the call: the time is the stage's, launches included.

Sizes are fluid-particle targets (benchmarks/scenes.py), overridable with
TWINSPH_BENCH_CPU_SIZES / TWINSPH_BENCH_GPU_SIZES, e.g. "2:1e3 2:1e4 3:1e4" (dim:size).
The CPU defaults keep the reference's run to a couple of minutes on two cores.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from twinsph import Simulation
from twinsph.backends import gpu_available

from .scenes import dam_break, dam_break_body, parse_size

DEFAULT_CPU_SIZES = "2:1e3 2:1e4 2:1e5 3:1e4"
DEFAULT_GPU_SIZES = "2:1e4 2:1e5 2:1e6 3:1e5 3:1e6"
GPU_OK, GPU_DETAIL = gpu_available()
STAGES = ("build_table", "compute_density_pressure", "compute_force", "advect", "move_body")


def parse_sizes(text: str) -> list[tuple[int, float]]:
    """'2:1e3 3:1e4' -> [(2, 1000.0), (3, 10000.0)]; raises naming the bad entry."""
    out = []
    for entry in text.split():
        dim, _, size = entry.partition(":")
        if dim not in ("2", "3") or not size:
            raise ValueError(f"size entry {entry!r} is not valid: expected dim:size, e.g. 2:1e5")
        out.append((int(dim), parse_size(size)))
    return out


def cases() -> list:
    """(backend, precision, dim, size) parameters; GPU ones skip without a device."""
    params = []
    for dim, size in parse_sizes(os.environ.get("TWINSPH_BENCH_CPU_SIZES", DEFAULT_CPU_SIZES)):
        params.append(pytest.param("reference", "float64", dim, size,
                                   id=f"reference-float64-{dim}d-{size:.0e}"))
    skip_gpu = pytest.mark.skipif(not GPU_OK, reason=f"needs a CUDA device: {GPU_DETAIL}")
    for dim, size in parse_sizes(os.environ.get("TWINSPH_BENCH_GPU_SIZES", DEFAULT_GPU_SIZES)):
        for precision in ("float32", "float64"):
            params.append(pytest.param("gpu", precision, dim, size,
                                       marks=[pytest.mark.gpu, skip_gpu],
                                       id=f"gpu-{precision}-{dim}d-{size:.0e}"))
    return params


_SIMULATIONS: dict[tuple, Simulation] = {}


def simulation(backend: str, precision: str, dim: int, size: float, with_body: bool):
    """One Simulation per configuration, kept for the session (the stages of a size share
    it; the GPU ones are kept on the device, at most a few hundred MB at 1e6)."""
    key = (backend, precision, dim, size, with_body)
    if key not in _SIMULATIONS:
        scene = dam_break_body(size, dim) if with_body else dam_break(size, dim)
        sim = Simulation(scene, backend=backend,
                         precision=precision if backend == "gpu" else None)
        sim.step()  # compiles advect (and move_body) now, not in the first timed round
        _SIMULATIONS[key] = sim
    return _SIMULATIONS[key]


def stage_call(sim: Simulation, stage: str):
    """A function that runs `stage` once as a step would (see the module docstring)."""
    backend = sim.backend
    dt = sim._dt  # the backend's handle: a float, or a device scalar on the GPU
    half_dt = 0.5 * dt  # once, outside the timed call (a device op on the GPU)
    calls = {
        "build_table": lambda: backend.build_table(),
        "compute_density_pressure": lambda: backend.compute_density_pressure(half_dt),
        "compute_force": lambda: backend.compute_force(),
        "advect": lambda: backend.advect("kick", dt, sim._clock),
        "move_body": lambda: backend.move_body("kick", dt),
    }
    run = calls[stage]
    if sim.backend_name != "gpu":
        return run
    import cupy

    device = cupy.cuda.Device()

    def run_and_wait():
        run()
        device.synchronize()

    return run_and_wait


@pytest.mark.parametrize("stage", STAGES)
@pytest.mark.parametrize(("backend", "precision", "dim", "size"), cases())
def test_stage(benchmark, backend, precision, dim, size, stage):
    sim = simulation(backend, precision, dim, size, with_body=stage == "move_body")
    run = stage_call(sim, stage)
    run()  # warm: a first call may compile or fill caches
    n = sim.particle_counts["total"]
    benchmark.group = f"{stage} {dim}D fluid~{size:.0e}"
    benchmark.extra_info.update({"n_particles": n, "n_fluid": sim.particle_counts["fluid"],
                                 "n_body": sim.particle_counts["body"], "backend": backend,
                                 "precision": precision, "dim": dim, "stage": stage,
                                 "device": sim.backend.device})
    benchmark(run)
    seconds = benchmark.stats.stats.median
    benchmark.extra_info["ns_per_particle"] = 1e9 * seconds / n
    # the repeated calls must have left a state worth timing: finite positions, velocities,
    # densities (a NaN would have made the pair loops' branches, and the timing, another's)
    particles, _ = sim.backend.state()
    for name in ("x", "v", "rho"):
        assert np.isfinite(getattr(particles, name)).all(), f"{stage} left non-finite {name}"
    assert seconds > 0
