"""Where the one-pass integrator stops in float32: the dam break of the GPU sweep
(benchmarks/sweep.py, a/dx = 50, integrator 'verlet-dualsphysics') run to 0.32 s in float32
and float64, and in float32 with one setting changed at a time (delta-SPH off, alpha 0.1,
CFL 0.1, a/dx 25 and 100). One JSON row per run: steps, time reached, wall time, and the
fault if it stopped.

    python -m benchmarks.onepass_float32 OUT.json        # on a machine with a GPU
"""

from __future__ import annotations

import json
import sys
import time

from twinsph import Simulation, SimulationFault, cases

COLUMN = 0.146  # a [m]
T_END = 0.32  # the sweep's dam-break run [s]
RUNS = [  # (precision, a/dx, changed setting)
    ("float32", 50, {}), ("float64", 50, {}), ("float32", 50, {"delta": 0.0}),
    ("float32", 50, {"alpha": 0.1}), ("float32", 25, {}), ("float32", 100, {}),
    ("float32", 50, {"cfl": 0.1}),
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


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__)
        return 2
    rows = []
    for precision, a_over_dx, changed in RUNS:
        rows.append(run_one(precision, a_over_dx, changed))
        print(json.dumps(rows[-1]), flush=True)
        with open(argv[0], "w") as f:  # after every run: a call cut short keeps what ran
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
