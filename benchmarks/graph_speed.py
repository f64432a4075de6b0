"""Small scenes with and without CUDA graphs: steps per second of whole runs on the GPU.

    python -m benchmarks.graph_speed [--sizes 1e4 3e4 1e5 3e5] [--out DIR] [--commit SHA]

Each row times `Simulation.run` over a fixed number of steps of a 2D dam break (float32),
after a warm-up run of the same scene has compiled every kernel, once with step graphs
(gpu/graph.py) and once without (Simulation(cuda_graphs=...)), side by side in one process; the
median of three timed runs, the device synchronised before the clock stops. Writes
graph_speed.json (card, date, command, commit).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import time
from pathlib import Path

COLUMN = 0.146  # dam-break column width a [m]; N_fluid = 2 (a/dx)^2


def timed_run(n_fluid: float, graphs: bool, steps: int) -> dict:
    import cupy

    from twinsph import Simulation, cases

    dx = COLUMN * (2.0 / n_fluid) ** 0.5
    samples = []
    for _ in range(4):  # the first compiles and warms up; three are timed
        sim = Simulation(cases.get("dam-break", 2, dx=dx), backend="gpu", precision="float32",
                         cuda_graphs=graphs)
        sim.run(1e9, max_steps=60, progress=False)  # past the capture
        cupy.cuda.Device().synchronize()
        start = time.perf_counter()
        sim.run(1e9, max_steps=steps, progress=False)
        cupy.cuda.Device().synchronize()
        samples.append(time.perf_counter() - start)
    seconds = statistics.median(samples[1:])
    graph = sim._step_graph
    return {
        "n_particles": sim.particle_counts["total"], "graphs": graphs, "steps": steps,
        "seconds_per_step": seconds / steps, "steps_per_second": steps / seconds,
        "ns_per_particle_step": 1e9 * seconds / steps / sim.particle_counts["total"],
        "graph_launches": graph.launches if graph else 0,
        "graph_failure": graph.failure if graph else None, "samples_s": samples[1:],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=float, default=[1e4, 3e4, 1e5, 3e5])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--out", type=Path, default=Path(os.environ.get("OUT", ".")))
    parser.add_argument("--commit", default="unknown")
    args = parser.parse_args(argv)
    from twinsph.gpu.backend import device_name

    rows = []
    for size in args.sizes:
        for graphs in (True, False):
            row = timed_run(size, graphs, args.steps)
            rows.append(row)
            print(f"N={row['n_particles']:>8} graphs={graphs!s:5} "
                  f"{row['steps_per_second']:8.0f} steps/s "
                  f"{1e6 * row['seconds_per_step']:7.1f} us/step "
                  f"launches={row['graph_launches']} {row['graph_failure'] or ''}", flush=True)
    result = {
        "card": device_name(), "date": datetime.datetime.now(datetime.UTC).isoformat(),
        "command": "python -m benchmarks.graph_speed " + " ".join(sys.argv[1:]),
        "git_commit": args.commit, "case": "dam-break 2D, float32, from rest",
        "timing": "median of 3 timed Simulation.run calls after a warm-up run; device "
                  "synchronised before and after",
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "graph_speed.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
