"""Multi-core CPU speed: ns per particle per step of the 'parallel' backend against the
serial reference, on a dam break (2D by default; velocity Verlet, float64).

    python -m benchmarks.cpu_speed [--dim 2] [--size 1e5] [--threads 1 2] [--steps 40]
                                   [--integrator verlet] [--out FILE]

The serial reference runs first (one thread), then the parallel backend at each thread
count (Numba's pool holds NUMBA_NUM_THREADS threads, by default one per core: ask for at
most that). Both run the same steps from the same scene and must end with identical
positions; the record says whether they did. Each figure is the median over repeated blocks
of steps, after warm-up steps (Numba compiled and cached before); the fastest block is kept
beside it (min_ns_per_particle_step), the steadier figure on a shared machine whose memory
speed drifts from minute to minute (docs/decisions.md, *The dev machine drifts*). Writes a
JSON record with
the CPU, its cores, the date, the command and the commit (benchmarks/record.py; --out a
file or a folder, benchmarks/results/ by default).
Target (issue 6): on n cores, less than 610/n ns per particle-step.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

import twinsph
from twinsph import cases

from .record import run_record, write_record
from .reference_speed import dam_break_dx


def time_backend(scene, backend: str, steps: int, repeats: int) -> tuple[dict, np.ndarray]:
    sim = twinsph.Simulation(scene, backend=backend)
    sim.run(1.0, progress=False, max_steps=3)  # warm-up
    n = sim.particle_counts["total"]
    stage_start = dict(sim.stage_times)
    per_step = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            sim.step()
        per_step.append((time.perf_counter() - start) / steps)
    median = statistics.median(per_step)
    stages = {k: 1e9 * (v - stage_start[k]) / (steps * repeats) / n
              for k, v in sim.stage_times.items()}
    row = {"backend": backend, "device": sim.backend.device, "particles": n,
           "fluid": sim.particle_counts["fluid"], "steps": sim.steps,
           "median_s_per_step": median, "ns_per_particle_step": 1e9 * median / n,
           "min_ns_per_particle_step": 1e9 * min(per_step) / n,
           "samples_s_per_step": per_step,
           "stage_ns_per_particle_step": stages, "integrator": sim.params.integrator}
    return row, sim.backend.state()[0].x


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--size", type=float, default=1e5, help="fluid particles (about)")
    parser.add_argument("--threads", type=int, nargs="*", default=None,
                        help="thread counts for the parallel backend (default: 1 and all)")
    parser.add_argument("--steps", type=int, default=40, help="steps per timed block")
    parser.add_argument("--repeats", type=int, default=5, help="timed blocks per backend")
    parser.add_argument("--integrator", default="verlet",
                        help="e.g. verlet-dualsphysics (one neighbour pass a step)")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    pool = numba.config.NUMBA_NUM_THREADS
    threads = args.threads or sorted({1, pool})
    for count in threads:
        if not 1 <= count <= pool:
            raise SystemExit(f"--threads {count} is not valid: Numba's pool holds {pool} "
                             "threads (set NUMBA_NUM_THREADS)")
    dx = dam_break_dx(args.size, args.dim)
    scene = cases.get("dam-break", dim=args.dim, dx=dx, integrator=args.integrator)
    serial, x_serial = time_backend(scene, "reference", args.steps, args.repeats)
    serial["threads"] = 1
    rows = [serial]
    print(f"reference, 1 thread: {serial['ns_per_particle_step']:8.1f} ns/particle-step "
          f"(fastest block {serial['min_ns_per_particle_step']:.1f}; {serial['particles']} "
          "particles)", flush=True)
    for count in threads:
        numba.set_num_threads(count)
        row, x = time_backend(scene, "parallel", args.steps, args.repeats)
        row["threads"] = count
        row["speedup_over_reference"] = (serial["ns_per_particle_step"]
                                         / row["ns_per_particle_step"])
        row["target_ns"] = 610.0 / count if args.dim == 2 else None  # issue 6: 2D only
        row["same_positions_as_reference"] = bool(np.array_equal(x, x_serial))
        rows.append(row)
        target = f" (target < {row['target_ns']:.0f})" if row["target_ns"] else ""
        print(f"parallel, {count:2d} threads: {row['ns_per_particle_step']:8.1f} "
              f"ns/particle-step (fastest block {row['min_ns_per_particle_step']:.1f}), "
              f"{row['speedup_over_reference']:.2f}x the reference"
              f"{target}, identical: {row['same_positions_as_reference']}", flush=True)
    record = run_record("cpu_speed", with_card=False)
    record.update({
        "case": f"dam-break {args.dim}D",
        "dx": dx,
        "numba_threads": pool,
        "threading_layer": numba.threading_layer(),
        "rows": rows,
    })
    stem = f"cpu_speed-{args.dim}d" + ("" if args.integrator == "verlet" else f"-{args.integrator}")
    out = write_record(record, args.out, stem)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
