"""The serial reference against PySPH's serial `dam_break_2d` on the same machine (issue 6).

    python -m benchmarks.pysph_compare --pysph-python /tmp/pysph/bin/python
                                       [--steps 1500] [--runs 3] [--out FILE]

PySPH is not a dependency: install it in a scratch virtual environment and name its
interpreter (`python -m venv /tmp/pysph; /tmp/pysph/bin/pip install wheel "cython<3.1" mako
cyarray compyle; /tmp/pysph/bin/pip install --no-build-isolation pysph==1.0b2`). Its
example runs `--runs` times, `--no-openmp --disable-output --max-steps STEPS` (one thread, no
files; its first run, which compiles the example's kernels, is not timed), and its own
"Run took" line over its particle count gives ns per particle-step. After each of its runs
the reference (one thread) runs the twinsph dam break with the same number of fluid
particles under each integrator, and the ratio is taken within the round (the record gives
the median of the rounds' ratios and every round): 'verlet-dualsphysics' is the
like-for-like case, one neighbour walk a step as PySPH's integrator makes one acceleration
evaluation a step. Both figures are given per particle (all of them, walls included, as
each code counts) and per fluid particle, since PySPH's dam break has 0.73 boundary
particles per fluid one and twinsph's ~0.25.
Target (issue 6): the reference at most 0.45x PySPH's ns per particle-step.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
from pathlib import Path

from twinsph import cases

from .cpu_speed import time_backend
from .record import run_record, write_record
from .reference_speed import dam_break_dx

EXAMPLE = "pysph.examples.dam_break_2d"


def run_pysph(python: str, steps: int, workdir: Path) -> dict:
    """One run of PySPH's example: its particle counts and its own run time."""
    command = [python, "-m", EXAMPLE, "--no-openmp", "--disable-output",
               "--max-steps", str(steps)]
    done = subprocess.run(command, cwd=workdir, capture_output=True, text=True, check=True)
    text = done.stdout + done.stderr
    fluid = int(re.search(r"fluid:\s*(\d+)", text).group(1))
    total = int(re.search(r"Total:\s*(\d+)", text).group(1))
    seconds = float(re.search(r"Run took:\s*([0-9.]+)", text).group(1))
    return {"fluid": fluid, "particles": total, "run_s": seconds, "steps": steps}


def time_reference(fluid: int, integrator: str, steps: int, repeats: int) -> dict:
    """The reference's median time a step (benchmarks.cpu_speed's timing) on the twinsph dam
    break with `fluid` fluid particles."""
    scene = cases.get("dam-break", dim=2, dx=dam_break_dx(fluid, 2), integrator=integrator)
    row, _ = time_backend(scene, "reference", steps, repeats)
    row["ns_per_fluid_particle_step"] = 1e9 * row["median_s_per_step"] / row["fluid"]
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pysph-python", required=True,
                        help="the interpreter of a virtual environment with PySPH installed")
    parser.add_argument("--steps", type=int, default=1500, help="PySPH steps per run")
    parser.add_argument("--runs", type=int, default=3, help="timed PySPH runs")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    workdir = Path.cwd() / "runs" / "pysph_compare"
    workdir.mkdir(parents=True, exist_ok=True)
    run_pysph(args.pysph_python, 10, workdir)  # compiles the example's kernels
    # PySPH's runs and the reference's timings taken in turn, round after round, and the
    # ratio taken within each round: a machine whose speed drifts from minute to minute
    # (docs/decisions.md, *The dev machine drifts*) then moves both sides of a ratio alike
    integrators = ("verlet-dualsphysics", "verlet")
    runs, timings = [], {integrator: [] for integrator in integrators}
    for _ in range(args.runs):
        run = run_pysph(args.pysph_python, args.steps, workdir)
        run["ns_per_particle_step"] = 1e9 * run["run_s"] / (run["steps"] * run["particles"])
        run["ns_per_fluid_particle_step"] = 1e9 * run["run_s"] / (run["steps"] * run["fluid"])
        runs.append(run)
        for integrator in integrators:
            row = time_reference(run["fluid"], integrator, steps=200, repeats=3)
            row["over_pysph"] = row["ns_per_particle_step"] / run["ns_per_particle_step"]
            row["over_pysph_per_fluid_particle"] = (row["ns_per_fluid_particle_step"]
                                                    / run["ns_per_fluid_particle_step"])
            timings[integrator].append(row)
    pysph = {key: statistics.median(run[key] for run in runs)
             for key in ("ns_per_particle_step", "ns_per_fluid_particle_step")}
    print(f"PySPH {EXAMPLE}, {runs[0]['particles']} particles ({runs[0]['fluid']} fluid): "
          f"{pysph['ns_per_particle_step']:.0f} ns/particle-step, "
          f"{pysph['ns_per_fluid_particle_step']:.0f} per fluid particle (median of "
          f"{len(runs)})", flush=True)
    rows = []
    for integrator in integrators:
        rounds = timings[integrator]
        row = {key: statistics.median(r[key] for r in rounds)
               for key in ("ns_per_particle_step", "ns_per_fluid_particle_step",
                           "over_pysph", "over_pysph_per_fluid_particle")}
        row.update({"integrator": integrator, "particles": rounds[0]["particles"],
                    "fluid": rounds[0]["fluid"], "rounds": rounds})
        rows.append(row)
        each = ", ".join(f"{r['over_pysph']:.2f}" for r in rounds)
        print(f"reference, {integrator}, {row['particles']} particles ({row['fluid']} fluid): "
              f"{row['ns_per_particle_step']:.0f} ns/particle-step, "
              f"{row['over_pysph']:.2f}x PySPH (per fluid particle "
              f"{row['over_pysph_per_fluid_particle']:.2f}x; target 0.45x): the median of "
              f"the rounds' ratios, which were {each}", flush=True)
    record = run_record("pysph_compare", with_card=False)
    record.update({"pysph_example": EXAMPLE, "pysph_runs": runs, "pysph_median": pysph,
                   "reference": rows, "target_over_pysph": 0.45})
    out = write_record(record, args.out, "pysph_compare-2d")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
