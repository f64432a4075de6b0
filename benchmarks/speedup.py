"""Speed-up study: the GPU (float32 and float64) over the serial reference, against N.

    python -m benchmarks.speedup [--dim 2] [--sizes 1e4 3e4 1e5 3e5 1e6]
    python -m benchmarks.speedup --plot-only benchmarks/results/speedup-2d-<card>.json
    python -m benchmarks.speedup --from-gpu-bench benchmarks/results/gpu_bench-<card>.json

All three are timed in one run on the same machine (the reference on one of its cores), on
the same dam break, velocity Verlet, one force evaluation per step (benchmarks/timing.py):
the ratio moves with the host core, so it means nothing across machines. The reference is
timed for a few steps only at large N (each takes seconds). Writes
benchmarks/results/speedup-<dim>d-<card>.json and docs/figures/speedup.png.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .figures import plot_speedup
from .record import run_record, write_record
from .scaling import time_size
from .scenes import parse_size

FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "speedup.png"


def speedups(rows: list[dict]) -> dict[str, list[dict]]:
    """{precision: [{n_particles, speedup}]}: reference seconds over GPU seconds per step."""
    reference = {r["n_particles"]: r["seconds_per_step"] for r in rows
                 if r["backend"] == "reference"}
    out: dict[str, list[dict]] = {}
    for r in rows:
        if r["backend"] == "gpu" and r["n_particles"] in reference:
            out.setdefault(r["precision"], []).append(
                {"n_particles": r["n_particles"],
                 "speedup": reference[r["n_particles"]] / r["seconds_per_step"]})
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--sizes", type=parse_size, nargs="*",
                        default=[1e4, 3e4, 1e5, 3e5, 1e6])
    parser.add_argument("--precisions", nargs="*", default=["float32", "float64"])
    parser.add_argument("--gpu-min-time", type=float, default=0.5,
                        help="seconds of timed GPU steps per size and precision")
    parser.add_argument("--reference-min-time", type=float, default=2.0,
                        help="seconds of timed reference steps per size (at least 2 steps)")
    parser.add_argument("--out", default=None, help="JSON file or folder")
    parser.add_argument("--figure", default=str(FIGURE), help="'' for no figure")
    parser.add_argument("--plot-only", default=None, metavar="JSON")
    parser.add_argument("--from-gpu-bench", default=None, metavar="JSON",
                        help="a gpu_check.sh gpu_bench.json: its h/dx = 1.5 rows")
    parser.add_argument("--commit", default=None)
    args = parser.parse_args(argv)
    if args.from_gpu_bench:
        bench = json.loads(Path(args.from_gpu_bench).read_text())
        record = {key: bench.get(key) for key in ("card", "date", "command", "git_commit")}
        record.update({"benchmark": "speedup", "dim": 2, "case": bench["case"],
                       "from": args.from_gpu_bench, "timing": bench["timing"],
                       "cpu": "the GPU machine's host CPU",
                       "integrator": "verlet (one force evaluation per step)",
                       "reference_threads": 1,
                       "rows": [r for r in bench["rows"] if r.get("h_over_dx", 1.5) == 1.5]})
        record["speedup"] = speedups(record["rows"])
        card = str(record["card"]).replace("NVIDIA ", "").replace(" ", "-")
        path = Path(args.out or Path(args.from_gpu_bench).parent
                    / f"speedup-2d-{card}-{str(record['date'])[:10]}.json")
        path.write_text(json.dumps(record, indent=2))
        print(f"wrote {path}")
        for precision, points in record["speedup"].items():
            print(f"speed-up {precision}: " + ", ".join(
                f"N={p['n_particles']} {p['speedup']:.0f}x" for p in points))
        if args.figure:
            print(f"wrote {plot_speedup(record, args.figure)}")
        return 0
    if args.plot_only:
        record = json.loads(Path(args.plot_only).read_text())
        print(f"wrote {plot_speedup(record, args.figure)}")
        return 0
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    if not ok:
        parser.error(f"the speed-up study needs a CUDA device: {detail}")
    record = run_record("speedup", args.commit)
    record.update({"dim": args.dim, "case": f"dam-break {args.dim}D (twinsph.cases), from rest",
                   "integrator": "verlet (one force evaluation per step)",
                   "reference_threads": 1, "rows": []})
    for target in args.sizes:
        for precision in args.precisions:
            row = time_size(target, args.dim, "gpu", precision, args.gpu_min_time)
            row["backend"] = "gpu"
            record["rows"].append(row)
            print(f"gpu {precision} N={row['n_particles']}: "
                  f"{row['ns_per_particle_step']:.2f} ns/particle-step", flush=True)
        row = time_size(target, args.dim, "reference", None, args.reference_min_time)
        row["backend"] = "reference"
        record["rows"].append(row)
        print(f"reference N={row['n_particles']}: {row['ns_per_particle_step']:.1f} "
              f"ns/particle-step ({len(row['samples_s'])} steps)", flush=True)
    record["speedup"] = speedups(record["rows"])
    for precision, points in record["speedup"].items():
        print(f"speed-up {precision}: " + ", ".join(
            f"N={p['n_particles']} {p['speedup']:.0f}x" for p in points))
    path = write_record(record, args.out, f"speedup-{args.dim}d")
    print(f"wrote {path}")
    if args.figure:
        print(f"wrote {plot_speedup(record, args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
