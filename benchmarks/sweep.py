"""Run time against error (issue 4): resolution sweep and one change at a time around the default.

    python -m benchmarks.sweep CASE [--backend reference|gpu] [--resolutions 10,15,20]
        [--base R] [--precisions float32,float64] [--only resolution,kernel,...]
        [--merge] [--dry-run] [--plot-only] [--out benchmarks/results] [--figures docs/figures]

For a validation case (`benchmarks.validation_cases`): the resolutions at the case's fixed
scheme (on the GPU in each precision asked for), then at the base resolution (default: the
middle one) one option changed at a time: kernel (cubic spline, h/dx 1.3), h/dx (1.2 and
2.0 with Wendland), artificial viscosity alpha (0, 0.05, 0.1), delta-SPH off or in the
form Molteni & Colagrossi (2009) published (delta_method 'molteni'; the default is
Fourtakas et al. 2019's, less its hydrostatic part), density by
summation, the predictor-corrector and the one-pass 'verlet-dualsphysics' integrators (the
latter only where the scene can run it: no bodies), CFL 0.1 and 0.4, the no-slip walls
(wall_slip 'no-slip', Adami et al. 2012 eqs. 22-23, beside the default 'wall-velocity'),
dynamic boundary
particles (boundary 'dbc': scenes with tank walls and no bodies) and the poster's repulsive
walls (boundary 'repulsive'), measured beside the default but never recommended: the walls
are chosen for robustness, not by this sweep's allowance. Each run gives (wall
time, the case's main error); a run that stops on a fault is kept with its message and no
error. Writes benchmarks/results/sweep-<case>-<backend>.{md,json} and docs/figures/pareto-<case>.png
(error against wall time on log axes, the Pareto front joined), and states the recommended
setting: the variant at the base resolution with the lowest error among those costing at
most 1.5 times the default's wall time, if it lowers the default's error by 2% of it or more
(the default unless another beats it there: a time step that moves the dam break's front by
a millionth does not).
The sweep's simulated time is the case's `sweep_t_end` (the front data only, for the dam
breaks; 2 s for the hydrostatic tank), so its errors are those measures at that time.
--dry-run prints every run with its particles, steps and estimated seconds; --plot-only redraws
from the saved JSON and recommends again by the rule of the code. --merge keeps the
saved runs of the options not run now (with --only: add a variant without rerunning all;
--only leaves the resolution runs out unless it names `resolution`).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import sys
from pathlib import Path

from benchmarks import validation_cases
from benchmarks.cost import estimate_run
from benchmarks.errors import pareto_front
from benchmarks.plots import plot_pareto
from benchmarks.runner import RunRecord, default_precision, run_validation
from benchmarks.validation import parse_resolutions
from twinsph.output import git_commit

ROOT = Path(__file__).resolve().parent.parent

#: option -> [(label, scheme overrides)], each changed alone around the case's default.
OPTIONS = {
    "kernel": [("cubic spline, h/dx 1.3", {"kernel": "cubic"})],
    "h_over_dx": [("h/dx 1.2", {"h_over_dx": 1.2}), ("h/dx 2.0", {"h_over_dx": 2.0})],
    "alpha": [("alpha 0", {"alpha": 0.0}), ("alpha 0.05", {"alpha": 0.05}),
              ("alpha 0.1", {"alpha": 0.1})],
    "delta": [("delta-SPH off", {"delta": 0.0}),
              ("delta as published (Molteni)", {"delta_method": "molteni"})],
    "density_method": [("summation density", {"density_method": "summation"})],
    "integrator": [("predictor-corrector", {"integrator": "predictor-corrector"}),
                   ("verlet-dualsphysics", {"integrator": "verlet-dualsphysics"})],
    "cfl": [("CFL 0.1", {"cfl": 0.1}), ("CFL 0.4", {"cfl": 0.4})],
    "wall_slip": [("no-slip walls", {"wall_slip": "no-slip"})],
    "boundary": [("dynamic boundary particles", {"boundary": "dbc"}),
                 ("the poster's repulsive walls", {"boundary": "repulsive"})],
}
#: Options the sweep measures but does not recommend: the walls' model is chosen for
#: robustness (every shipped case runs through its impacts with the walls that carry pressure;
#: docs/decisions.md, "The default boundary"), which overrides the sweep's cost allowance.
NOT_RECOMMENDED = frozenset({"boundary"})
WALL_ALLOWANCE = 1.5  # a recommended variant may cost this much more than the default
MIN_GAIN = 0.02  # ... and must lower the default's error by this share of it, at least


def plan(vcase, backend: str, resolutions, base: int, precisions, only) -> list[dict]:
    """The runs: {'group', 'label', 'resolution', 'precision', 'overrides'}."""
    runs = []
    for precision in precisions if not only or "resolution" in only else ():
        for res in resolutions:
            runs.append({"group": f"resolution ({precision})",
                         "label": f"{vcase.length_label}/dx={res}",
                         "resolution": res, "precision": precision, "overrides": {}})
    for option, variants in OPTIONS.items():
        if option in vcase.sweep_skip or (only and option not in only):
            continue
        for label, overrides in variants:
            try:  # a variant the scene cannot run (one-pass Verlet with a body) is left out
                vcase.scene(base, overrides).resolve()
            except ValueError as refused:
                print(f"{option}: {label} left out for {vcase.name}: {refused}")
                continue
            runs.append({"group": option, "label": label, "resolution": base,
                         "precision": precisions[0], "overrides": overrides})
    return runs


def merged(saved: list[dict], new: list[dict]) -> list[dict]:
    """The saved points with those of the same (group, label, resolution, precision) as a
    new one replaced, the new ones added after."""
    def key(p):
        return p["group"], p["label"], p["resolution"], p["precision"]

    fresh = {key(p) for p in new}
    return [p for p in saved if key(p) not in fresh] + new


def recommend(vcase, points, base: int, precision: str) -> dict:
    """The lowest-error setting at the base resolution within WALL_ALLOWANCE of the
    default's wall time (see the module docstring)."""
    default = next((p for p in points if p["resolution"] == base and not p["overrides"]
                    and p["precision"] == precision), None)
    if default is None or not math.isfinite(default["error"]):
        return {"setting": "case default", "why": "the default run at the base resolution "
                "has no error to compare with"}
    candidates = [p for p in points if p["resolution"] == base and p["precision"] == precision
                  and p.get("group") not in NOT_RECOMMENDED and math.isfinite(p["error"])
                  and p["wall_time"] <= WALL_ALLOWANCE * default["wall_time"]]
    best = min(candidates, key=lambda p: p["error"])
    if best["error"] > (1.0 - MIN_GAIN) * default["error"]:
        best = default  # a tie within the measure's noise does not beat the default
    if best is default or not best["overrides"]:
        return {"setting": "case default", "overrides": {}, "error": default["error"],
                "why": "no single change at the base resolution lowered the error within "
                f"{WALL_ALLOWANCE}x the default's wall time"}
    return {"setting": best["label"], "overrides": best["overrides"], "error": best["error"],
            "default_error": default["error"],
            "why": f"lowest error at {vcase.length_label}/dx={base} within {WALL_ALLOWANCE}x "
            "the default's wall time"}


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def write_outputs(vcase, points, rec, stem: Path, figure: Path, command: str, backend: str,
                  device: str, t_end: float, date: str | None = None,
                  commit: str | None = None) -> None:
    """The table, the JSON and the Pareto figure (`date`, `commit` of the runs: today's and
    the checkout's unless given)."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    date, commit = date or _dt.date.today().isoformat(), commit or git_commit()
    front = set(pareto_front([p["wall_time"] for p in points], [p["error"] for p in points]))
    lines = [f"# Run time against error: {vcase.name} ({backend})", "",
             f"Command: `{command}`  ", f"Date: {date}; git commit {commit}; device: "
             f"{device}.  ",
             f"Error: `{vcase.primary}` at the data's times, over a run of {t_end:.4g} s "
             f"simulated. Wall time: the time loop (set-up and compilation excluded). "
             "'*': on the Pareto front.", ""]
    if backend == "reference":
        lines += ["Reference backend (serial Numba, CPU), coarse resolutions.", ""]
    lines += ["| group | setting | resolution | precision | particles | steps | wall [s] "
              "| error | status |", "|---|---|---|---|---|---|---|---|---|"]
    for i, p in enumerate(points):
        mark = " *" if i in front else ""
        lines.append(f"| {p['group']} | {p['label']}{mark} | {p['resolution']} | "
                     f"{p['precision']} | {p['particles']} | {p['steps']} | "
                     f"{_fmt(p['wall_time'])} | {_fmt(p['error'])} | "
                     f"{'ok' if not p['fault'] else 'stopped: ' + p['fault']} |")
    lines += ["", f"Recommended setting for {vcase.name}: **{rec['setting']}** "
              f"({rec['why']}).", ""]
    stem.with_suffix(".md").write_text("\n".join(lines) + "\n")
    stem.with_suffix(".json").write_text(json.dumps(
        {"case": vcase.name, "command": command, "date": date, "commit": commit,
         "backend": backend, "device": device, "t_end": t_end,
         "error": vcase.primary, "points": points, "recommended": rec}, indent=1))
    shown, title = figure_points(vcase, stem, backend, points, device, t_end)
    plot_pareto(shown, figure, title, vcase.primary)


def figure_points(vcase, stem: Path, backend: str, points, device: str, t_end: float):
    """The figure shows this sweep and, if its JSON is beside it, the other backend's (the
    groups prefixed by backend), with one Pareto front over both: (points, title)."""
    other = "gpu" if backend == "reference" else "reference"
    other_json = stem.with_name(f"sweep-{vcase.name}-{other}.json")
    where = "reference backend (CPU), coarse" if backend == "reference" else f"GPU ({device})"
    if not other_json.is_file():
        return points, f"{vcase.name}: error against wall time, {where}; " \
            f"{t_end:.3g} s simulated"
    saved = json.loads(other_json.read_text())
    both = [{**p, "group": f"{backend}: {p['group']}"} for p in points]
    both += [{**p, "group": f"{other}: {p['group']}"} for p in saved["points"]]
    devices = {backend: device, other: saved.get("device", other)}
    return both, (f"{vcase.name}: error against wall time; reference = "
                        f"{devices['reference']}, gpu = {devices['gpu']}; {t_end:.3g} s "
                        "simulated")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.sweep",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("case", choices=list(validation_cases.CASES))
    parser.add_argument("--backend", choices=("reference", "gpu"), default="reference")
    parser.add_argument("--resolutions", help="comma-separated (default: the case's)")
    parser.add_argument("--base", type=int, help="resolution of the one-at-a-time runs "
                        "(default: the middle resolution)")
    parser.add_argument("--precisions", help="comma-separated, e.g. float32,float64 "
                        "(default: float64 on the reference, float32,float64 on the GPU)")
    parser.add_argument("--only", help="comma-separated options to vary: resolution,"
                        + ",".join(OPTIONS))
    parser.add_argument("--merge", action="store_true",
                        help="keep the saved runs of the options not run now")
    parser.add_argument("--dry-run", action="store_true")
    parser.add_argument("--plot-only", action="store_true", help="redraw from the saved JSON")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"))
    args = parser.parse_args(argv)
    command = "python -m benchmarks.sweep " + " ".join(argv if argv is not None
                                                       else sys.argv[1:])
    vcase = validation_cases.get(args.case)
    stem = Path(args.out) / f"sweep-{vcase.name}-{args.backend}"
    figure = Path(args.figures) / f"pareto-{vcase.name}.png"
    t_end = vcase.sweep_t_end or vcase.t_end
    if args.plot_only:  # the saved runs, recommended from again by the rule of now
        saved = json.loads(stem.with_suffix(".json").read_text())
        variants = [p for p in saved["points"] if not p["group"].startswith("resolution")]
        rec = (recommend(vcase, saved["points"], variants[0]["resolution"],
                         variants[0]["precision"]) if variants else saved["recommended"])
        write_outputs(vcase, saved["points"], rec, stem, figure,
                      saved["command"], saved["backend"], saved["device"], saved["t_end"],
                      saved["date"], saved["commit"])
        print(f"redrew {figure} and {stem}.md")
        return 0
    try:
        resolutions = parse_resolutions(args.resolutions, vcase.resolutions[args.backend])
    except ValueError as error:
        parser.error(str(error))
    base = args.base or resolutions[len(resolutions) // 2]
    if args.precisions:
        precisions = [p.strip() for p in args.precisions.split(",")]
    else:
        precisions = ["float64"] if args.backend == "reference" else ["float32", "float64"]
    bad = [p for p in precisions if p not in ("float32", "float64")
           or (args.backend == "reference" and p != "float64")]
    if bad:
        parser.error(f"--precisions={bad[0]!r} is not valid: expected float64 on the "
                     "reference, float32 or float64 on the gpu")
    only = [o.strip() for o in args.only.split(",")] if args.only else None
    if only and any(o not in ("resolution", *OPTIONS) for o in only):
        parser.error(f"--only={args.only!r} is not valid: expected some of resolution, "
                     f"{', '.join(OPTIONS)}")
    runs = plan(vcase, args.backend, resolutions, base, precisions, only)
    if args.dry_run:
        total = 0.0
        for r in runs:
            est = estimate_run(vcase.scene(r["resolution"], r["overrides"]), t_end,
                               args.backend, r["precision"], samples=vcase.sample_count)
            total += est.seconds
            print(f"{r['group']:22s} {r['label']:24s} {vcase.length_label}/dx="
                  f"{r['resolution']:<4d} {r['precision']}: {est.particles} particles, "
                  f"~{est.steps} steps, ~{est.seconds:.1f} s")
        print(f"{vcase.name}: {len(runs)} runs, ~{total:.0f} s in all on {args.backend}")
        return 0
    points, device = [], ""
    for r in runs:
        record: RunRecord = run_validation(vcase, r["resolution"], args.backend,
                                           r["precision"] or default_precision(args.backend),
                                           overrides=r["overrides"], t_end=t_end)
        device = device or record.device
        error = record.metrics.get(vcase.primary, math.nan) if record.fault is None \
            else math.nan
        points.append({**r, "wall_time": record.wall_time, "error": error,
                       "particles": record.particles, "steps": record.steps,
                       "fault": record.fault or "", "estimate_s": record.estimate_s})
        print(f"{r['group']:22s} {r['label']:24s} {vcase.length_label}/dx={r['resolution']:<4d}"
              f" {r['precision']}: wall {record.wall_time:.2f} s, error {_fmt(error)}"
              f"{' STOPPED ' + record.fault if record.fault else ''}", flush=True)
    if args.merge and stem.with_suffix(".json").exists():
        saved = json.loads(stem.with_suffix(".json").read_text())
        points = merged(saved["points"], points)
        command = f"{saved['command']}; then {command}"
    rec = recommend(vcase, points, base, precisions[0])
    write_outputs(vcase, points, rec, stem, figure, command, args.backend, device, t_end)
    print(f"recommended: {rec['setting']} ({rec['why']})")
    print(f"wrote {stem}.md/.json and {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
