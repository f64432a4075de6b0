"""Where the one-pass integrator stops in float32: the dam break of the GPU sweep
(benchmarks/sweep.py, a/dx = 50, integrator 'verlet-dualsphysics') run to 0.32 s in float32
and float64, and in float32 with one setting changed at a time (delta-SPH off, alpha 0.1,
CFL 0.1, a/dx 25 and 100, the diffusion from rho^{n-1}: delta_lagged). One JSON row per
run: steps, time reached, wall time, and the fault if it stopped.

    python -m benchmarks.onepass_float32 OUT.json        # on a machine with a GPU
    python -m benchmarks.onepass_float32 --trace OUT.json [--particle 398] [--from-step 2600]
                                                        [--to-step 2800] [--backend gpu]
                                                        [--delta-lagged]

--trace follows one particle (scene index) at a/dx = 50 in float32 and float64, step by
step from --from-step until it stops or reaches --to-step: its position, speed, density,
continuity rate, pressure and fluid neighbour count, and the phase of the step (an Euler
step every 40th), to see what grows before the density leaves its band (`--delta-lagged`:
the same with the diffusion from rho^{n-1}). `--backend
reference` runs the trace on the CPU (float64 only), to check the tool.
"""

from __future__ import annotations

import json
import time

import numpy as np

from twinsph import Simulation, SimulationFault, cases
from twinsph.scene import VERLET_EULER_EVERY

COLUMN = 0.146  # a [m]
T_END = 0.32  # the sweep's dam-break run [s]
RUNS = [  # (precision, a/dx, changed setting)
    ("float32", 50, {}), ("float64", 50, {}), ("float32", 50, {"delta": 0.0}),
    ("float32", 50, {"alpha": 0.1}), ("float32", 25, {}), ("float32", 100, {}),
    ("float32", 50, {"cfl": 0.1}), ("float32", 50, {"delta_lagged": True}),
]


def run_one(precision: str, a_over_dx: int, changed: dict) -> dict:
    scene = cases.get("dam-break", 2, dx=COLUMN / a_over_dx,
                      integrator="verlet-dualsphysics", **changed)
    sim = Simulation(scene, backend="gpu", precision=precision)
    start = time.perf_counter()
    try:
        sim.run(T_END, progress=False)
        verdict = "ok"
    except SimulationFault as fault:
        verdict = f"stopped: {fault}"
    return {"precision": precision, "a_over_dx": a_over_dx, "changed": changed,
            "steps": sim.steps, "t": sim.t, "wall_s": time.perf_counter() - start,
            "verdict": verdict}


def trace(particle: int, first: int, last: int, backend: str, precisions,
          delta_lagged: bool = False) -> list[dict]:
    """Rows of (precision, step, t, phase, x, |v|, rho, drho, p, fluid neighbours) of one
    particle over steps first..last of the a/dx = 50 dam break, or to where it stopped."""
    rows = []
    for precision in precisions:
        scene = cases.get("dam-break", 2, dx=COLUMN / 50, integrator="verlet-dualsphysics",
                          delta_lagged=delta_lagged)
        sim = Simulation(scene, backend=backend, precision=precision)
        fault = None
        try:
            sim.run(T_END, progress=False, max_steps=first)
            while sim.steps < last:
                phase = "euler" if sim.steps % VERLET_EULER_EVERY == 0 else "verlet"
                sim.run(T_END, progress=False, max_steps=1)
                particles, _ = sim.backend.state()
                rates = sim.backend.derivatives()
                rows.append({
                    "precision": precision or "float64", "step": sim.steps, "t": sim.t,
                    "phase": phase, "x": particles.x[particle].tolist(),
                    "speed": float(np.linalg.norm(particles.v[particle])),
                    "rho": float(particles.rho[particle]),
                    "drho": float(rates["drho"][particle]),
                    "p": float(particles.p[particle]),
                    "fluid_neighbours": int(sim.backend.fluid_neighbour_counts()[particle])})
        except SimulationFault as error:
            fault = str(error)
        rows.append({"precision": precision or "float64", "end": sim.steps, "fault": fault})
    return rows


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--trace", action="store_true")
    parser.add_argument("--particle", type=int, default=398)
    parser.add_argument("--from-step", type=int, default=2600)
    parser.add_argument("--to-step", type=int, default=2800)
    parser.add_argument("--backend", choices=("gpu", "reference"), default="gpu")
    parser.add_argument("--delta-lagged", action="store_true",
                        help="trace with the diffusion from rho^{n-1}")
    args = parser.parse_args(argv)
    if args.trace:
        precisions = ("float32", "float64") if args.backend == "gpu" else (None,)
        rows = trace(args.particle, args.from_step, args.to_step, args.backend, precisions,
                     args.delta_lagged)
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)
        for row in rows:
            if "end" in row:
                print(json.dumps(row), flush=True)
        return 0
    rows = []
    for precision, a_over_dx, changed in RUNS:
        rows.append(run_one(precision, a_over_dx, changed))
        print(json.dumps(rows[-1]), flush=True)
        with open(args.out, "w") as f:  # after every run: a call cut short keeps what ran
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
