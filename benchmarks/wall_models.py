"""The wall models side by side: each validation case's main error and run time at several
resolutions, with the poster's repulsive walls (boundary='repulsive', Monaghan 2005), dynamic
boundary particles (boundary='dbc', Crespo et al. 2007) and the generalised wall (the
default, boundary='adami', Adami et al. 2012), the last also with each of its slip
conditions named (adami-wall-velocity, adami-no-slip: wall_slip, Adami et al. 2012 eqs.
22-23).

    python -m benchmarks.wall_models [--cases dam-break dam-break-square]
        [--resolutions 10 15 20] [--backend reference|parallel|gpu] [--set alpha=0.1]
        [--out DIR_OR_FILE]

Each case runs to its sweep's end time (benchmarks/validation_cases.py `sweep_t_end`: the
front data only for the dam breaks) or to `--t-end`, at the case's settings, once per wall
model, and the JSON record (benchmarks/record.py) holds one row per run: case, resolution,
wall model, error, wall time, particles, the fault if it stopped, and the largest fluid speed
where it ended.
"""

from __future__ import annotations

import argparse
import math

from benchmarks import validation_cases
from benchmarks.record import run_record, write_record
from benchmarks.runner import run_validation

WALL_MODELS = {"repulsive": {"boundary": "repulsive"}, "dbc": {"boundary": "dbc"},
               "adami": {"boundary": "adami"},
               # the generalised wall's two slip conditions, named whatever the default
               "adami-wall-velocity": {"boundary": "adami", "wall_slip": "wall-velocity"},
               "adami-no-slip": {"boundary": "adami", "wall_slip": "no-slip"}}


def run(cases, resolutions, backend: str, models=tuple(WALL_MODELS),
        t_end: float | None = None, common: dict | None = None) -> list[dict]:
    rows = []
    for name in cases:
        vcase = validation_cases.get(name)
        case_t_end = t_end or vcase.sweep_t_end or vcase.t_end
        for resolution in resolutions:
            for model in models:
                overrides = {**(common or {}), **WALL_MODELS[model]}
                record = run_validation(vcase, resolution, backend, None, overrides=overrides,
                                        t_end=case_t_end)
                error = (record.metrics.get(vcase.primary, math.nan) if record.fault is None
                         else math.nan)
                rows.append({"case": name, "resolution": resolution, "boundary": model,
                             "error": error, "wall_time": record.wall_time,
                             "particles": record.particles, "fault": record.fault,
                             "largest_fluid_speed": record.largest_fluid_speed})
                print(f"{name:18s} {vcase.length_label}/dx={resolution:<4d} {model:9s} "
                      f"error {error:.4f}, wall {record.wall_time:.2f} s, "
                      f"{record.particles} particles, largest fluid speed "
                      f"{record.largest_fluid_speed:.4g} m/s", flush=True)
    return rows


def parse_setting(item: str) -> tuple[str, object]:
    """'alpha=0.1' -> ('alpha', 0.1): a number where it reads as one, else the text."""
    name, sep, value = item.partition("=")
    if not sep:
        raise SystemExit(f"--set {item!r}: expected NAME=VALUE")
    try:
        return name, float(value)
    except ValueError:
        return name, value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["dam-break", "dam-break-square"])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[10, 15, 20])
    parser.add_argument("--backend", choices=("reference", "parallel", "gpu"),
                        default="reference",
                        help="gpu: the case's default precision (float32)")
    parser.add_argument("--boundaries", nargs="+", choices=tuple(WALL_MODELS),
                        default=list(WALL_MODELS))
    parser.add_argument("--t-end", type=float, default=None,
                        help="simulated time [s] (default: the case's sweep end time)")
    parser.add_argument("--set", nargs="+", default=[], metavar="NAME=VALUE",
                        help="scheme parameters for every run (e.g. alpha=0.1)")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    common = dict(parse_setting(item) for item in args.set)
    record = run_record("wall_models", with_card=args.backend == "gpu")
    record["backend"] = args.backend
    record["common_settings"] = common
    record["rows"] = run(args.cases, args.resolutions, args.backend, args.boundaries,
                         args.t_end, common)
    path = write_record(record, args.out, "wall_models")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
