"""Validation against experiment and analytic solutions (issue 4), at three or more resolutions.

    python -m benchmarks.validation CASE [--backend reference|gpu] [--precision P]
        [--resolutions 10,15,20] [--out benchmarks/results] [--figures docs/figures]
        [--t-end T] [--scheme recommended|default] [--dry-run] [--plot-only]

CASE is one of `benchmarks.validation_cases.CASES` (dam-break, dam-break-square, buchner,
hydrostatic, taylor-green, water-entry), 'all', or 'summary' (rewrites
validation-summary-<backend>-<precision>.md from the saved runs; 'all' writes it too). Writes
benchmarks/results/validation-<case>-<backend>-<precision>.{md,csv,json} (the table, one row
per resolution, and the observed order of convergence of each error) and
docs/figures/validation-<case>[-gpu].png (simulation against the data at every resolution).
The scheme is fixed per case before comparing and is the same at every resolution: by
default (`--scheme recommended`) the case's defaults with the setting its run-time-against-
error sweep recommends (`benchmarks/results/sweep-<case>-reference.json`, "recommended";
`python -m benchmarks.sweep CASE`), or the case's defaults alone with `--scheme default`
(files and figure then end in `-default`). --dry-run
prints the runs and their estimated cost; --plot-only redraws the figure and the table from
the JSON of an earlier run. The default resolutions are small on the reference (CPU) and
larger on the GPU (`ValidationCase.resolutions`).
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import sys
from pathlib import Path

from benchmarks import validation_cases
from benchmarks.cost import estimate_run
from benchmarks.errors import observed_orders
from benchmarks.plots import plot_validation
from benchmarks.runner import RunRecord, default_precision, run_validation
from twinsph.output import git_commit

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "benchmarks" / "results"


def recommended_overrides(name: str, sweeps: Path = SWEEPS) -> tuple[dict, str]:
    """(scheme overrides, their label) that the case's committed reference sweep
    recommends; ({}, 'case default') where it has none."""
    path = sweeps / f"sweep-{name}-reference.json"
    if not path.is_file():
        return {}, "case default (no sweep saved)"
    rec = json.loads(path.read_text())["recommended"]
    return dict(rec.get("overrides") or {}), rec["setting"]
ORDER_KEYS = ("Z", "Z-1", "eta", "error", "error at t_end", "relative error",
              "mean relative error")


def parse_resolutions(text: str | None, default) -> list[int]:
    if text is None:
        return list(default)
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--resolutions={text!r} is not valid: expected integers "
                         "separated by commas, e.g. 10,15,20") from None
    if not values or any(v < 4 for v in values):
        raise ValueError(f"--resolutions={text!r} is not valid: expected integers >= 4")
    return sorted(values)


def has_order(metric: str) -> bool:
    return metric.rsplit(": ", 1)[-1] in ORDER_KEYS


def metric_groups(records) -> dict[str, list[str]]:
    """{series vs data: [its metric keys]} in first-seen order."""
    groups: dict[str, list[str]] = {}
    for rec in records:
        for key in rec.metrics:
            group, _, name = key.rpartition(": ")
            groups.setdefault(group or "run", [])
            if key not in groups[group or "run"]:
                groups[group or "run"].append(key)
    return groups


def _fmt(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def write_tables(vcase, records, stem: Path, command: str, date: str | None = None,
                 commit: str | None = None, setting: str | None = None) -> None:
    """The markdown table (one per series and data set), a CSV and the JSON of all runs
    (`date` and `commit` of the runs: today's and the checkout's unless given)."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    date, commit = date or _dt.date.today().isoformat(), commit or git_commit()
    first = records[0]
    lines = [
        f"# Validation: {vcase.name} ({first.backend}, {first.precision})",
        "",
        f"Command: `{command}`  ",
        f"Date: {date}; git commit {commit}; device: "
        f"{first.device or first.backend}.  ",
        f"Scheme: the `{vcase.case}` case's defaults"
        + (f" with {vcase.scheme}" if vcase.scheme else "")
        + (f", and the sweep's recommended setting: {setting} {first.overrides}"
           if first.overrides else "")
        + f", case parameters {vcase.case_params}; the same at every resolution.  ",
        f"Simulated time: {first.t_end:.4g} s. Resolution = {vcase.length_label}/dx "
        f"({vcase.length_label} = {vcase.length} m). Wall time: the time loop "
        "(set-up and compilation excluded).",
        "",
    ]
    if first.backend == "reference":
        lines += ["Reference backend (serial Numba on the CPU), coarse resolutions: "
                  "these show the measure and its trend, not the targets' resolution.", ""]
    lines += ["| resolution | dx [m] | particles | steps | wall [s] | status |",
              "|---|---|---|---|---|---|"]
    for r in records:
        status = "ok" if r.fault is None else f"stopped: {r.fault}"
        lines.append(f"| {r.resolution} | {r.dx:.4g} | {r.particles} | {r.steps} | "
                     f"{r.wall_time:.3g} | {status} |")
    for group, keys in metric_groups(records).items():
        names = [k.rpartition(": ")[2] for k in keys]
        lines += ["", f"**{group}**", "", "| resolution | " + " | ".join(names) + " |",
                  "|---" * (len(names) + 1) + "|"]
        for r in records:
            lines.append(f"| {r.resolution} | "
                         + " | ".join(_fmt(r.metrics.get(k, math.nan)) for k in keys) + " |")
        ordered = [k for k in keys if has_order(k)]
        if ordered and len(records) > 1:
            lines.append("")
            for k in ordered:
                dx = [r.dx for r in records if r.metrics]
                orders = observed_orders(dx, [r.metrics.get(k, math.nan)
                                              for r in records if r.metrics])
                pair = ", ".join(_fmt(p) for p in orders["pairwise"])
                lines.append(f"Observed order of `{k.rpartition(': ')[2]}`: "
                             f"{pair} (successive pairs); fit {_fmt(orders['fit'])}.  ")
    finest = next((r for r in reversed(records) if r.metrics), None)
    if vcase.targets and finest is not None:
        lines += ["", f"Targets of issue 4 (at the finest resolution here, "
                  f"{vcase.length_label}/dx = {finest.resolution}):"]
        for metric, limit in vcase.targets:
            value = finest.metrics.get(metric, math.nan)
            verdict = "met" if value <= limit else "not met"
            lines.append(f"- `{metric}` <= {limit:g}: {_fmt(value)}, {verdict}")
    data_notes = sorted({(ref.label, ref.data, ref.scored) for ref in vcase.references})
    if data_notes:
        lines += ["", "Data (twinsph/data):"]
        lines += [f"- {label}: `{data}.csv`" + ("" if scored else " (plotted, not scored)")
                  for label, data, scored in data_notes]
    stem.with_suffix(".md").write_text("\n".join(lines) + "\n")
    keys = [k for group in metric_groups(records).values() for k in group]
    with stem.with_suffix(".csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["resolution", "dx", "particles", "steps", "wall_time", "fault", *keys])
        for r in records:
            writer.writerow([r.resolution, r.dx, r.particles, r.steps, r.wall_time,
                             r.fault or "", *(r.metrics.get(k, math.nan) for k in keys)])
    stem.with_suffix(".json").write_text(json.dumps(
        {"case": vcase.name, "command": command, "date": date, "commit": commit,
         "setting": setting, "runs": [r.to_json() for r in records]}, indent=1))


def figure_title(vcase, records) -> str:
    r = records[0]
    where = "reference backend (CPU), coarse" if r.backend == "reference" else \
        f"GPU ({r.device}), {r.precision}"
    return (f"{vcase.name}: simulation at {vcase.length_label}/dx = "
            f"{', '.join(str(x.resolution) for x in records)} against data; {where}")


def run_case(name, args, command) -> list[RunRecord]:
    vcase = validation_cases.get(name)
    precision = args.precision or default_precision(args.backend)
    resolutions = parse_resolutions(args.resolutions, vcase.resolutions[args.backend])
    t_end = args.t_end or vcase.t_end
    suffix = "-default" if args.scheme == "default" else ""
    stem = Path(args.out) / f"validation-{vcase.name}-{args.backend}-{precision}{suffix}"
    # the reference's figures are the docs' own; the GPU's sit beside them, named so
    where = "" if args.backend == "reference" else f"-{args.backend}"
    figure = Path(args.figures) / f"validation-{vcase.name}{where}{suffix}.png"
    overrides, setting = ({}, "case default") if args.scheme == "default" else \
        recommended_overrides(vcase.name)
    if args.plot_only:
        saved = json.loads(stem.with_suffix(".json").read_text())
        records = [RunRecord.from_json(r) for r in saved["runs"]]
        for r in records:  # the measures are functions of the saved series: a new one
            if r.series and r.fault is None:  # applies to earlier runs too
                r.metrics = vcase.metrics(r.series)
        write_tables(vcase, records, stem, saved["command"], saved["date"], saved["commit"],
                     saved.get("setting"))
        plot_validation(vcase, records, figure, figure_title(vcase, records))
        print(f"{vcase.name}: redrew {figure} and {stem}.md from {stem}.json")
        return records
    if args.dry_run:
        total = 0.0
        for res in resolutions:
            est = estimate_run(vcase.scene(res, overrides), t_end, args.backend, precision,
                               samples=vcase.sample_count)
            total += est.seconds
            print(f"{vcase.name} {vcase.length_label}/dx={res}: {est.particles} particles, "
                  f"~{est.steps} steps, ~{est.seconds:.0f} s on {args.backend} {precision}")
        print(f"{vcase.name} ({setting}): ~{total:.0f} s in all")
        return []
    records = []
    for res in resolutions:
        rec = run_validation(vcase, res, args.backend, precision, overrides=overrides,
                             t_end=t_end, progress=args.progress)
        records.append(rec)
        main = rec.metrics.get(vcase.primary, math.nan)
        status = "ok" if rec.fault is None else f"STOPPED: {rec.fault}"
        print(f"{vcase.name} {vcase.length_label}/dx={res}: {rec.particles} particles, "
              f"{rec.steps} steps, {rec.wall_time:.1f} s (estimated {rec.estimate_s:.0f} s); "
              f"{vcase.primary} = {_fmt(main)}; {status}", flush=True)
    write_tables(vcase, records, stem, command, setting=setting)
    plot_validation(vcase, records, figure, figure_title(vcase, records))
    print(f"wrote {stem}.md/.csv/.json and {figure}")
    return records


def write_summary(out: Path, backend: str, precision: str) -> Path | None:
    """One table over the cases saved in `out` for this backend and precision: each case's
    main error and its targets at every resolution, with the observed order."""
    lines = [f"# Validation summary ({backend}, {precision})", "",
             "Each row: a case's error as `python -m benchmarks.validation CASE` measured it "
             "(see validation-CASE-*.md for every measure, its data and command).", "",
             "| case | scheme | measure | resolutions | error at each resolution "
             "| observed order (fit) | target | at the finest |",
             "|---|---|---|---|---|---|---|---|"]
    found = False
    for name, vcase in validation_cases.CASES.items():
        path = out / f"validation-{name}-{backend}-{precision}.json"
        if not path.is_file():
            continue
        found = True
        saved = json.loads(path.read_text())
        records = [RunRecord.from_json(r) for r in saved["runs"]]
        setting = saved.get("setting") or "case default"
        done = [r for r in records if r.metrics]
        limits = dict(vcase.targets)
        for metric in dict.fromkeys([vcase.primary, *limits]):
            values = [r.metrics.get(metric, math.nan) for r in done]
            order = observed_orders([r.dx for r in done], values)["fit"] \
                if has_order(metric) else math.nan
            limit = limits.get(metric)
            verdict = "" if limit is None or not values else \
                ("met" if values[-1] <= limit else "not met")
            lines.append(f"| {name} | {setting} | {metric} | "
                         + ", ".join(str(r.resolution) for r in done) + " | "
                         + ", ".join(_fmt(v) for v in values) + f" | {_fmt(order)} | "
                         + ("" if limit is None else f"<= {limit:g}") + f" | {verdict} |")
    if not found:
        return None
    path = out / f"validation-summary-{backend}-{precision}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.validation",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("case", choices=[*validation_cases.CASES, "all", "summary"],
                        help="a case, 'all', or 'summary' (the table over the saved cases)")
    parser.add_argument("--backend", choices=("reference", "gpu"), default="reference")
    parser.add_argument("--precision", choices=("float32", "float64"))
    parser.add_argument("--resolutions", help="comma-separated spacings across the case's "
                        "length scale (default: the case's, per backend)")
    parser.add_argument("--t-end", type=float, help="simulated time [s] (default: the case's)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    parser.add_argument("--figures", default=str(ROOT / "docs" / "figures"))
    parser.add_argument("--scheme", choices=("recommended", "default"), default="recommended",
                        help="the case's defaults with its sweep's recommended setting "
                        "(default), or the defaults alone")
    parser.add_argument("--dry-run", action="store_true", help="print the runs and their cost")
    parser.add_argument("--plot-only", action="store_true", help="redraw from the saved JSON")
    parser.add_argument("--progress", action="store_true")
    args = parser.parse_args(argv)
    if args.backend == "reference" and args.precision == "float32":
        parser.error("--precision float32 is not valid with --backend reference (float64 only)")
    command = "python -m benchmarks.validation " + " ".join(argv if argv is not None
                                                            else sys.argv[1:])
    if args.case == "summary":
        path = write_summary(Path(args.out), args.backend,
                             args.precision or default_precision(args.backend))
        print(f"wrote {path}" if path else f"no saved validation runs in {args.out}")
        return 0
    names = list(validation_cases.CASES) if args.case == "all" else [args.case]
    try:
        for name in names:
            run_case(name, args, command)
    except ValueError as error:
        parser.error(str(error))
    if args.case == "all" and not args.dry_run:
        precision = args.precision or default_precision(args.backend)
        print(f"wrote {write_summary(Path(args.out), args.backend, precision)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
