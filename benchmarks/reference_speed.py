"""Reference speed: ns per particle per step of the serial Numba oracle on a dam break.

    python -m benchmarks.reference_speed [--sizes 4e3 1e5] [--dim3 1e5] [--out FILE]

One thread, velocity Verlet (the default; one force evaluation per step), float64. Each size
runs a few warm-up steps (Numba compiled and cached before), then times repeated blocks of
steps and reports the median. Writes a JSON record with the machine, date, command and
commit (benchmarks/results/ by default).
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import twinsph
from twinsph import cases
from twinsph.output import git_commit, versions


def dam_break_dx(target: float, dim: int, a: float = 0.146) -> float:
    """dx giving about `target` fluid particles in the n^2 = 2 column (a x 2a [x a])."""
    volume = 2 * a * a if dim == 2 else 2 * a**3
    return (volume / target) ** (1.0 / dim)


def time_case(dim: int, target: float, steps: int, repeats: int,
              backend: str = "reference") -> dict:
    dx = dam_break_dx(target, dim)
    scene = cases.get("dam-break", dim=dim, dx=dx)
    sim = twinsph.Simulation(scene, backend=backend)
    sim.run(1.0, progress=False, max_steps=3)  # warm-up
    n = sim.particle_counts["total"]
    per_step = []
    stage_start = dict(sim.stage_times)
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
        per_step.append((time.perf_counter() - start) / steps)
    stages = {k: 1e9 * (v - stage_start[k]) / (steps * repeats) / n
              for k, v in sim.stage_times.items()}
    median = statistics.median(per_step)
    return {"dim": dim, "particles": n, "fluid": sim.particle_counts["fluid"], "dx": dx,
            "steps_per_repeat": steps, "repeats": repeats, "median_s_per_step": median,
            "ns_per_particle_step": 1e9 * median / n,
            "stage_ns_per_particle_step": stages, "integrator": sim.params.integrator}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="*", default=[4e3, 1e5])
    parser.add_argument("--dim3", type=float, nargs="*", default=[1e5])
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    rows = []
    for dim, sizes in ((2, args.sizes), (3, args.dim3)):
        for target in sizes:
            steps = max(3, int(2e6 / target))
            row = time_case(dim, target, steps=min(steps, 200), repeats=5)
            rows.append(row)
            print(f"{dim}D {row['particles']:>8d} particles: "
                  f"{row['ns_per_particle_step']:8.1f} ns/particle-step", flush=True)
    record = {
        "benchmark": "reference_speed",
        "machine": platform.processor() or platform.machine(),
        "node": platform.node(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": "python -m benchmarks.reference_speed " + " ".join(sys.argv[1:]),
        "git_commit": git_commit(),
        "versions": versions(),
        "threads": 1,
        "rows": rows,
    }
    out = Path(args.out or f"benchmarks/results/reference_speed-{platform.node()}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
