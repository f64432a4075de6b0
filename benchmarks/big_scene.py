"""One large scene taking steps on one card: the 3D dam break at ~1e8 particles (issue 6).

    python -m benchmarks.big_scene [--dim 3] [--size 8.2e7] [--steps 3] [--precision float32]
                                   [--backend gpu] [--out DIR_OR_FILE]

`--size` is the fluid-particle target (benchmarks.scenes.dam_break); the tank's walls come on
top (8.2e7 fluid makes ~1.0e8 in all in 3D). Reports, into a JSON record: the set-up time
(scene to particles, host to device, kernels compiled), the device memory the scene holds
(CuPy's pool: its live arrays after set-up, and all it holds after the steps, the sort's
cached work space included, each over the particle count) beside the estimate that
`gpu/layout.py` checks before it allocates, and the time of each of `--steps` single steps
(between CUDA events; the kernels were compiled in the set-up). The reference
backend runs the same code at small sizes, so the tool is tested on a CPU.
"""

from __future__ import annotations

import argparse
import statistics
import time

from twinsph import Simulation

from .record import run_record, write_record
from .scenes import dam_break, parse_size
from .timing import device_bytes_in_use, device_bytes_reserved


def timed_step(sim: Simulation) -> float:
    """Seconds of one step, the device's queue included."""
    if sim.backend_name != "gpu":
        start = time.perf_counter()
        sim.step()
        return time.perf_counter() - start
    import cupy

    begin, end = cupy.cuda.Event(), cupy.cuda.Event()
    begin.record()
    sim.step()
    end.record()
    end.synchronize()
    return cupy.cuda.get_elapsed_time(begin, end) * 1e-3


def run(dim: int, size: float, steps: int, backend: str, precision: str | None) -> dict:
    scene = dam_break(size, dim)
    on_gpu = backend == "gpu"
    before = device_bytes_in_use() if on_gpu else 0
    reserved_before = device_bytes_reserved() if on_gpu else 0
    start = time.perf_counter()
    sim = Simulation(scene, backend=backend, precision=precision)
    setup_s = time.perf_counter() - start
    n = sim.particle_counts["total"]
    row = {"dim": dim, "target_fluid": size, "n_particles": n,
           "n_fluid": sim.particle_counts["fluid"], "backend": backend,
           "precision": sim.backend.precision, "kernel": sim.params.kernel,
           "h_over_dx": sim.params.h_over_dx, "integrator": sim.params.integrator,
           "setup_s": setup_s}
    if on_gpu:
        import cupy

        held = device_bytes_in_use() - before
        row["gather"] = sim.backend.gather  # gpu/layout.py gather_mode
        row["device_bytes"] = held
        row["device_bytes_per_particle"] = held / n
        row["estimated_bytes"] = sim.backend.memory_needed  # checked before allocating
        free, total = cupy.cuda.runtime.memGetInfo()
        row["device_free_bytes"], row["device_total_bytes"] = int(free), int(total)
    samples = [timed_step(sim) for _ in range(steps)]
    sim._read_clock()
    sim._check()  # a fault in the steps is a failed demonstration, not a timing
    if on_gpu:
        reserved = device_bytes_reserved() - reserved_before
        row["device_bytes_reserved"] = reserved
        row["device_bytes_reserved_per_particle"] = reserved / n
    row.update({"step_s": samples, "seconds_per_step": statistics.median(samples),
                "ns_per_particle_step": 1e9 * statistics.median(samples) / n,
                "steps_taken": sim.steps, "t": sim.t})
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=3)
    parser.add_argument("--size", type=parse_size, default=8.2e7,
                        help="fluid particles (about); the walls come on top")
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--backend", choices=("gpu", "reference"), default="gpu")
    parser.add_argument("--precision", default=None, help="GPU: float32 (default) or float64")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps={args.steps} is not valid: expected at least 1")
    record = run_record("big_scene", with_card=args.backend == "gpu")
    row = run(args.dim, args.size, args.steps, args.backend,
              args.precision if args.backend == "gpu" else None)
    record["rows"] = [row]
    path = write_record(record, args.out, f"big_scene-{args.dim}d")
    memory = (f", {row['device_bytes_per_particle']:.0f} B/particle of live arrays, "
              f"{row['device_bytes_reserved_per_particle']:.0f} held by the pool after the "
              f"steps (estimate {row['estimated_bytes'] / row['n_particles']:.0f}, "
              f"{row['gather']} gather)"
              if "device_bytes" in row else "")
    print(f"{args.dim}D dam break, N = {row['n_particles']:,} ({row['n_fluid']:,} fluid), "
          f"{row['precision']}: set-up {row['setup_s']:.1f} s{memory}; {args.steps} steps, "
          f"median {row['seconds_per_step'] * 1e3:.1f} ms/step = "
          f"{row['ns_per_particle_step']:.2f} ns per particle-step; wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
