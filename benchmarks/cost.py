"""What a run will cost before it runs: particles, steps and seconds, for planning sweeps.

steps ~ t_end / dt with the acoustic limit of the Monaghan & Kos (1999) step,
dt ~ 0.9 CFL h / c0 (measured 0.95 CFL h / c0 in the 2D dam break on the reference; the
sound speed grows with density and the viscous term adds to c0), the viscous limit
0.125 h^2 / nu where a laminar nu is set, and twice the evaluations per step for the
predictor-corrector. Seconds per step, measured (docs/steps/11-speed.md and
benchmarks/results/): reference ~1,700 ns per particle-step on one core of the dev
machine; GPU (H100) 1.3 ns float32 and 2.3 ns float64 at 1e6 particles, with a floor of
~0.3 ms per step for small scenes (the host issuing the launches). Gauge samples copy the
state to the host: ~50 ns per particle and sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twinsph.geometry import build_particles

NS_PER_PARTICLE_STEP = {("reference", "float64"): 1700.0, ("gpu", "float32"): 1.3,
                        ("gpu", "float64"): 2.3}
STEP_FLOOR_S = {"reference": 0.0, "gpu": 3.0e-4}
SAMPLE_NS_PER_PARTICLE = 50.0
SETUP_S = {"reference": 1.0, "gpu": 1.0}  # scene build, first evaluation (compiles cached)


@dataclass(frozen=True)
class Estimate:
    particles: int
    steps: int
    seconds: float  # time loop plus set-up


def estimate_steps(params, t_end: float) -> int:
    dt = 0.9 * params.cfl * params.h / params.c0
    if params.nu > 0:
        dt = min(dt, params.cfl / 0.2 * 0.125 * params.h**2 / params.nu)
    return max(1, math.ceil(t_end / dt))


def estimate_run(scene, t_end: float, backend: str, precision: str,
                 samples: int = 400) -> Estimate:
    """Particles, steps and wall seconds of running `scene` to `t_end` on `backend`."""
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    n = particles.n
    steps = estimate_steps(params, t_end)
    evaluations = 2 if params.integrator == "predictor-corrector" else 1
    ns = NS_PER_PARTICLE_STEP.get((backend, precision), NS_PER_PARTICLE_STEP[("gpu", "float64")])
    per_step = max(STEP_FLOOR_S.get(backend, 0.0), n * ns * 1e-9) * evaluations
    sampling = samples * n * SAMPLE_NS_PER_PARTICLE * 1e-9 if backend == "gpu" else 0.0
    return Estimate(n, steps, steps * per_step + sampling + SETUP_S.get(backend, 2.0))
