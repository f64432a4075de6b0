"""What sampling gauges costs a run: the SPHERIC dam break on a box with its gauges.

    python -m benchmarks.gauge_cost [--dim 3] [--refine 1.5] [--t-end 0.1]
        [--interval 0.005] [--backend gpu] [--precision float32] [--out FILE]

The `dam-break-box` case at its default spacing over `--refine`, run from t = 0 to t_end
three times on one backend: without gauges, with the case's eight pressure probes and four
height gauges sampled every `--interval` s where the backend holds the state ('resident':
on the card for a GPU run, `twinsph.gauges`), and the same gauges sampled from a host copy
of the whole state ('host copy', as every gauge was read before the gauges ran where the
state lives). Each run's wall time (`simulate`'s time loop: set-up out, the first calls'
compilation measured apart, the gauges' own first calls made before) over particles x steps
gives ns per particle-step; the record holds the three and their ratios. Writes
benchmarks/results/gauge_cost-<machine>.json.
"""

from __future__ import annotations

import argparse

import twinsph
from twinsph import cases
from twinsph.gauges import Gauges

from .record import run_record, write_record

CASE = "dam-break-box"


class HostCopyGauges(Gauges):
    """The same gauges, read from the host copy of the state (`Recorder`: on_device off)."""

    on_device = False


def timed_run(scene, backend: str, precision, t_end: float, gauges, interval: float) -> dict:
    result = twinsph.simulate(scene, backend=backend, precision=precision, t_end=t_end,
                              progress=False, gauges=gauges,
                              sample_interval=interval if gauges is not None else t_end)
    wall = result.wall_time  # the time loop: set-up and the first calls' compilation out
    n = result.particle_counts["total"]
    return {"wall_s": wall, "steps": result.steps, "particles": n,
            "compile_s": result.compile_time,
            "samples": len(next(iter(result.gauges.values()))) if result.gauges else 0,
            "ns_per_particle_step": wall / (result.steps * n) * 1e9}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=3)
    parser.add_argument("--refine", type=float, default=1.5)
    parser.add_argument("--t-end", type=float, default=0.1)
    parser.add_argument("--interval", type=float, default=0.005)
    parser.add_argument("--backend", choices=("reference", "parallel", "gpu"), default="gpu")
    parser.add_argument("--precision", default=None)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    dx = cases.get(CASE, args.dim).dx / args.refine
    scene = cases.get(CASE, args.dim, dx=dx)
    resident = cases.gauges(CASE, args.dim, dx=dx)
    host_copy = HostCopyGauges(pressure_points=resident.pressure_points,
                               height_at=resident.height_at)
    # the gauges' first calls compile their array kernels (CuPy, once a process): outside
    warm = twinsph.Simulation(scene, backend=args.backend, precision=args.precision)
    resident.sample(0.0, warm.backend.gauge_particles(), warm.params, 0)
    del warm
    record = run_record("gauge_cost", with_card=args.backend == "gpu")
    record.update(case=CASE, dim=args.dim, dx=dx, t_end=args.t_end, interval=args.interval,
                  backend=args.backend, precision=args.precision, runs={})
    for name, gauges in (("none", None), ("resident", resident), ("host copy", host_copy)):
        row = timed_run(scene, args.backend, args.precision, args.t_end, gauges, args.interval)
        record["runs"][name] = row
        print(f"{name:>9}: {row['steps']} steps, {row['samples']} samples, "
              f"{row['wall_s']:.2f} s, {row['ns_per_particle_step']:.2f} ns per particle-step",
              flush=True)
    base = record["runs"]["none"]["wall_s"]
    record["ratios"] = {name: run["wall_s"] / base for name, run in record["runs"].items()}
    print("over the run without gauges: " + ", ".join(
        f"{name} {ratio:.3f}" for name, ratio in record["ratios"].items()))
    print(f"wrote {write_record(record, args.out, 'gauge_cost')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
