"""Scaling study: time per step and per stage against the number of particles N.

    python -m benchmarks.scaling --backend reference --dim 2 --sizes 1e3 3e3 1e4 ... 1e6
    python -m benchmarks.scaling --backend gpu --dim 3 --sizes 1e4 ... 5e6 [--precision float32]
    python -m benchmarks.scaling --plot-only benchmarks/results/scaling-*.json

2D or 3D dam break (benchmarks/scenes.py; sizes are fluid-particle targets, N counts the
walls too), velocity Verlet, one force evaluation per step, timed by benchmarks/timing.py.
The exponent b of t = a N^b is fitted by least squares in log-log; on the GPU only over
the saturated sizes. Which those are comes from a fit of t = t0 + c N^b over all sizes: t0
is the step's fixed cost (launches, the host, one thread's chain of dependent loads in a
pass that fills only part of the card), and a size is saturated when t0 is at most
FIXED_SHARE of its step time, it and every size above it; the sizes below are the
launch/latency-bound range, reported as such. On the reference the study also times the
neighbour search both ways at small N: the brute-force all-pairs finder
(reference/table.py brute_force_pairs, O(N^2)) against the cell list (build_table then
table_pairs, the same pairs), so the figure shows where the cell list wins.

Writes benchmarks/results/scaling-<backend>-<dim>d-<machine>.json (card or CPU, date,
command, commit) and redraws docs/figures/scaling.png from this run and the scaling JSONs
given with --with.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from .record import run_record, write_record
from .scenes import dam_break, parse_size
from .timing import build, device_bytes_in_use, time_steps

FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "scaling.png"
#: A size is saturated when the step's fixed cost t0 is at most this share of its time.
FIXED_SHARE = 0.2
#: The host issuing a step in at least this share of the step's time: the host may bind.
HOST_BOUND_SHARE = 0.8


def fit_exponent(n: list[float], t: list[float]) -> dict:
    """Least-squares fit of log t = log a + b log N: {'exponent', 'prefactor', 'points'}."""
    if len(n) < 2:
        return {"exponent": None, "prefactor": None, "points": len(n)}
    b, log_a = np.polyfit(np.log(n), np.log(t), 1)
    return {"exponent": float(b), "prefactor": float(math.exp(log_a)), "points": len(n)}


def fit_fixed_cost(n: list[float], t: list[float]) -> dict:
    """t = t0 + c N^b, t0 >= 0 and c > 0, least squares in relative error: for each b on a
    fine grid the best (t0, c) is linear; the b of the smallest residual wins."""
    n_arr, t_arr = np.asarray(n, float), np.asarray(t, float)
    if len(n_arr) < 3:
        return {"t0_s": None, "c": None, "exponent": None}
    best = None
    for b in np.arange(0.5, 1.5005, 0.001):
        design = np.stack([np.ones_like(n_arr), n_arr**b], axis=1) / t_arr[:, None]
        (t0, c), *_ = np.linalg.lstsq(design, np.ones_like(t_arr), rcond=None)
        if t0 < 0:  # no fixed cost: the pure power law of this b
            t0, c = 0.0, float(np.sum(n_arr**b / t_arr) / np.sum((n_arr**b / t_arr) ** 2))
        if c <= 0:
            continue
        residual = float(np.sum((t0 + c * n_arr**b - t_arr) ** 2 / t_arr**2))
        if best is None or residual < best[0]:
            best = (residual, float(t0), float(c), float(b))
    if best is None:
        return {"t0_s": None, "c": None, "exponent": None}
    return {"t0_s": best[1], "c": best[2], "exponent": best[3],
            "rms_relative_error": math.sqrt(best[0] / len(n_arr))}


def saturated_rows(rows: list[dict], t0: float | None) -> list[dict]:
    """The rows, from the largest N down, whose step time the fixed cost t0 is at most
    FIXED_SHARE of (the contiguous run ending at the largest N)."""
    ordered = sorted(rows, key=lambda r: r["n_particles"])
    if t0 is None:
        return ordered
    run: list[dict] = []
    for row in reversed(ordered):
        if t0 > FIXED_SHARE * row["seconds_per_step"]:
            break
        run.append(row)
    return list(reversed(run))


def summarise(rows: list[dict], backend: str) -> dict:
    """The fitted exponent of the step time (and of each stage) over the range that counts."""
    ordered = sorted(rows, key=lambda r: r["n_particles"])
    model = fit_fixed_cost([r["n_particles"] for r in ordered],
                           [r["seconds_per_step"] for r in ordered])
    fitted, note = ordered, "all sizes"
    if backend == "gpu":
        fitted = saturated_rows(ordered, model["t0_s"])
        note = (f"saturated sizes: the fixed cost t0 = {(model['t0_s'] or 0) * 1e3:.3f} ms "
                f"(fit t = t0 + c N^b) is at most {FIXED_SHARE:.0%} of the step; below "
                "them the step is launch/latency-bound")
        if len(fitted) < 2:
            fitted = ordered[-2:]
            note = ("fewer than two saturated sizes: fitted over the largest two (add "
                    "larger sizes for a saturated range)")
    n = [r["n_particles"] for r in fitted]
    out = {"fit": fit_exponent(n, [r["seconds_per_step"] for r in fitted]),
           "fit_cpu_time": (fit_exponent(n, [r["cpu_seconds_per_step"] for r in fitted])
                            if all("cpu_seconds_per_step" in r for r in fitted) else None),
           # against the fluid count: the pair loops run over fluid particles, and the
           # tank's walls are most of N at small sizes (6 of 7 particles at 1e3 in 3D)
           "fit_fluid": fit_exponent([r["n_fluid"] for r in fitted], [
               r.get("cpu_seconds_per_step", r["seconds_per_step"]) for r in fitted]),
           "fit_range": note, "fit_from_n": min(n) if n else None,
           "fit_to_n": max(n) if n else None, "fixed_cost_model": model, "stage_fits": {}}
    if backend == "gpu":
        out["saturated_from_n"] = out["fit_from_n"]
        out["launch_or_latency_bound_n"] = [r["n_particles"] for r in ordered
                                            if r["n_particles"] < out["fit_from_n"]]
        out["host_bound_n"] = [r["n_particles"] for r in ordered
                               if r["host_enqueue_s_per_step"]
                               >= HOST_BOUND_SHARE * r["seconds_per_step"]]
    for stage in fitted[0]["stage_seconds_per_step"] if fitted else []:
        times = [r["stage_seconds_per_step"][stage] for r in fitted]
        if all(t > 0 for t in times):
            out["stage_fits"][stage] = fit_exponent(n, times)["exponent"]
    out["local_exponents"] = [
        {"from_n": a["n_particles"], "to_n": b["n_particles"],
         "exponent": math.log(b["seconds_per_step"] / a["seconds_per_step"])
         / math.log(b["n_particles"] / a["n_particles"])}
        for a, b in zip(ordered, ordered[1:], strict=False)]
    return out


def time_size(target: float, dim: int, backend: str, precision: str | None,
              min_time: float) -> dict:
    before = device_bytes_in_use() if backend == "gpu" else 0
    start = time.perf_counter()
    sim = build(dam_break(target, dim), backend, precision)
    setup = time.perf_counter() - start
    n = sim.particle_counts["total"]
    row = {"target_fluid": target, "n_particles": n, "n_fluid": sim.particle_counts["fluid"],
           "h_over_dx": sim.params.h_over_dx, "kernel": sim.params.kernel,
           "precision": sim.backend.precision, "setup_s": setup}
    if backend == "gpu":
        row["device_bytes_per_particle"] = (device_bytes_in_use() - before) / n
        row["gather"] = sim.backend.gather  # gpu/layout.py gather_mode
    row.update(time_steps(sim, min_time=min_time))
    row["ns_per_particle_step"] = 1e9 * row["seconds_per_step"] / n
    del sim
    if backend == "gpu":
        import gc

        import cupy

        gc.collect()
        cupy.get_default_memory_pool().free_all_blocks()
    return row


def neighbour_search_rows(sizes: list[float], dim: int, brute_max_n: int) -> list[dict]:
    """Seconds to find all pairs within the support, brute force and by the cell list, at
    the initial positions of each size (reference, one thread; second call timed)."""
    from twinsph.particles import LOST
    from twinsph.reference.table import brute_force_pairs, table_pairs

    rows = []
    for target in sizes:
        sim = build(dam_break(target, dim), "reference")
        be, pt = sim.backend, sim.backend.particles
        grid = be.grid

        def cell_list(be=be, pt=pt):
            be.build_table()
            return table_pairs(pt.x, be.grid, be.head, be.next_in_cell, be.cell_of)

        def brute(pt=pt, grid=grid):
            return brute_force_pairs(pt.x, pt.kind != LOST, grid.periodic, grid.box_length,
                                     grid.support)

        row = {"target_fluid": target, "n_particles": pt.n}
        for name, search in (("cell_list", cell_list), ("brute_force", brute)):
            if name == "brute_force" and pt.n > brute_max_n:
                continue
            pairs = search()  # compile / warm
            runs = []
            while not runs or (sum(runs) < 0.3 and len(runs) < 20):
                t0 = time.perf_counter()
                pairs = search()
                runs.append(time.perf_counter() - t0)
            row[f"{name}_s"] = min(runs)
            row[f"{name}_pairs"] = int(len(pairs))
        if "brute_force_pairs" in row and row["brute_force_pairs"] != row["cell_list_pairs"]:
            raise AssertionError(f"N={pt.n}: brute force found {row['brute_force_pairs']} "
                                 f"pairs, the cell list {row['cell_list_pairs']}")
        rows.append(row)
        print(f"  search N={pt.n:>8d}: cell list {row['cell_list_s'] * 1e3:9.2f} ms"
              + (f", brute force {row['brute_force_s'] * 1e3:9.2f} ms"
                 if "brute_force_s" in row else ""), flush=True)
    return rows


DEFAULT_SIZES = {
    ("reference", 2): [1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6],
    ("reference", 3): [1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6],
    ("gpu", 2): [1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7],
    ("gpu", 3): [1e4, 3e4, 1e5, 3e5, 1e6, 2e6, 5e6],
}
DEFAULT_SEARCH_SIZES = {2: [1e2, 3e2, 1e3, 3e3, 1e4], 3: [1e3, 3e3, 1e4]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("reference", "gpu"), default="reference")
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--sizes", type=parse_size, nargs="*", default=None,
                        help="fluid-particle targets (default: 1e3..1e6 reference, "
                             "1e4..1e7 (2D) / 5e6 (3D) GPU)")
    parser.add_argument("--precision", default=None, help="GPU: float32 (default) or float64")
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds of timed steps per size (reference: at least 2 steps)")
    parser.add_argument("--search-sizes", type=parse_size, nargs="*", default=None,
                        help="reference: sizes for the brute-force / cell-list pair search")
    parser.add_argument("--brute-max-n", type=int, default=40_000,
                        help="largest total N for the O(N^2) brute-force search")
    parser.add_argument("--out", default=None, help="JSON file or folder")
    parser.add_argument("--figure", default=str(FIGURE), help="'' for no figure")
    parser.add_argument("--with", dest="others", nargs="*", default=[],
                        help="other scaling JSONs drawn in the same figure")
    parser.add_argument("--plot-only", nargs="*", default=None, metavar="JSON",
                        help="only redraw the figure from these scaling JSONs")
    parser.add_argument("--commit", default=None)
    args = parser.parse_args(argv)
    from .figures import plot_scaling

    if args.plot_only is not None:
        records = [json.loads(Path(p).read_text()) for p in args.plot_only]
        print(f"wrote {plot_scaling(records, args.figure)}")
        return 0
    if args.backend == "gpu" and args.search_sizes:
        parser.error("--search-sizes: the pair search is timed on the reference only")
    sizes = args.sizes or DEFAULT_SIZES[(args.backend, args.dim)]
    record = run_record("scaling", args.commit, with_card=args.backend == "gpu")
    record.update({"backend": args.backend, "dim": args.dim,
                   "case": f"dam-break {args.dim}D (twinsph.cases), from rest",
                   "integrator": "verlet (one force evaluation per step)",
                   "threads": 1 if args.backend == "reference" else None, "rows": []})
    print(f"scaling: {args.backend} {args.dim}D, sizes {sizes}", flush=True)
    for target in sizes:
        row = time_size(target, args.dim, args.backend, args.precision, args.min_time)
        record["rows"].append(row)
        stages = ", ".join(f"{k} {v * 1e3:.3g}" for k, v in
                           row["stage_seconds_per_step"].items() if v > 0)
        cpu = row.get("cpu_seconds_per_step")
        print(f"  N={row['n_particles']:>9d}: {row['seconds_per_step'] * 1e3:10.3f} ms/step "
              f"{row['ns_per_particle_step']:9.2f} ns/particle-step (ms: {stages})"
              + (f" CPU time {cpu * 1e3:.3f} ms" if cpu is not None else "")
              + (f" host issue {row['host_enqueue_s_per_step'] * 1e3:.3f} ms"
                 if "host_enqueue_s_per_step" in row else ""), flush=True)
    record["summary"] = summarise(record["rows"], args.backend)
    if args.backend == "reference":
        search = args.search_sizes if args.search_sizes is not None else (
            DEFAULT_SEARCH_SIZES[args.dim])
        record["neighbour_search"] = neighbour_search_rows(search, args.dim, args.brute_max_n)
    summary = record["summary"]
    if summary["fit"]["exponent"] is not None:
        print(f"fitted exponent {summary['fit']['exponent']:.3f} over N = "
              f"{summary['fit_from_n']}..{summary['fit_to_n']} ({summary['fit_range']})")
        if summary["fit_cpu_time"]:
            print(f"on the process's CPU time: {summary['fit_cpu_time']['exponent']:.3f}")
        print(f"against the fluid particles: {summary['fit_fluid']['exponent']:.3f}")
    model = summary["fixed_cost_model"]
    if model["exponent"] is not None:
        print(f"t = t0 + c N^b: t0 = {model['t0_s'] * 1e3:.3f} ms, b = {model['exponent']:.3f}")
    precision = record["rows"][0]["precision"]
    stem = f"scaling-{args.backend}-{args.dim}d" + ("-float64" if precision == "float64" else "")
    path = write_record(record, args.out, stem)
    print(f"wrote {path}")
    if args.figure:
        others = [json.loads(Path(p).read_text()) for p in args.others]
        print(f"wrote {plot_scaling([record, *others], args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
