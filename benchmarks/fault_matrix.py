"""Where a wall model runs without a fault: every shipped case at its default spacing and
finer, each run to its end or to its first fault.

    python -m benchmarks.fault_matrix --backend gpu --boundary adami --out results.json
    python -m benchmarks.fault_matrix --backend parallel --boundary adami --dims 2
    python -m benchmarks.fault_matrix --dry-run       # the rows and their estimates only
    python -m benchmarks.fault_matrix --backend gpu --only water-entry --dims 2 --refines 4

The rows (`matrix`), on the GPU: in 2D every case at the default spacing, 2x and 4x finer,
in float32 and float64; in 3D every case at the default and 2x finer in float32 and at the
default in float64; the dam break on a box (SPHERIC test 2) in 3D at three spacings
(default, 1.5x and 2x finer) in both precisions to t = 1 s. On a CPU backend: every case at
its default spacing, float64, 2D (and 3D with --dims 3). The dam breaks run to t = 0.5 s at
least (past the impact on the wall or the body), the others to their suggested end.

Each row is an outcome: 'ran' (to its end), 'fault' (`twinsph.SimulationFault`: the step,
time and particle), 'refused' (the scene or backend refused the settings before any work),
'unfinished' (its wall-time allowance ran out first: the time it reached is kept) or 'not
run' (the call's budget ran out before it). Rows run cheapest first (particles x steps, from
`Simulation.estimate`), so a budget cut leaves out the costliest; the record is rewritten
after every row, so a call cut short keeps what it finished.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import twinsph
from twinsph import cases

from .record import run_record

#: Dam breaks run past their impact: at least this long [s].
DAM_BREAK_T_MIN = 0.5
DAM_BREAKS = ("dam-break", "dam-break-body", "dam-break-box")


@dataclass
class Row:
    case: str
    dim: int
    refine: float  # the spacing is the case's default over this
    precision: str
    t_end: float
    dx: float = 0.0
    particles: int = 0
    particle_steps: int = 0  # particles x the steps estimated to t_end
    outcome: str = "not run"
    detail: str = ""
    t_reached: float = 0.0
    steps: int = 0
    lost: int = 0
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)


def t_end_of(name: str, dim: int) -> float:
    t_end = cases.suggested_t_end(name, dim)
    if name in DAM_BREAKS:
        t_end = max(t_end if name != "dam-break-box" else 1.0, DAM_BREAK_T_MIN)
        if name != "dam-break-box":
            t_end = DAM_BREAK_T_MIN  # past the impact; the whole sloshing is the stress study's
    return t_end


def matrix(backend: str, dims: tuple[int, ...]) -> list[Row]:
    """The rows for `backend` in `dims` (see the module's docstring)."""
    rows = []
    if backend != "gpu":
        for dim in dims:
            rows += [Row(name, dim, 1.0, "float64", t_end_of(name, dim)) for name in cases.names()]
        return rows
    if 2 in dims:
        for name in cases.names():
            for refine in (1.0, 2.0, 4.0):
                for precision in ("float32", "float64"):
                    rows.append(Row(name, 2, refine, precision, t_end_of(name, 2)))
    if 3 in dims:
        for name in cases.names():
            refines = (1.0, 1.5, 2.0) if name == "dam-break-box" else (1.0, 2.0)
            for refine in refines:
                precisions = (("float32", "float64") if name == "dam-break-box" or refine == 1.0
                              else ("float32",))
                for precision in precisions:
                    rows.append(Row(name, 3, refine, precision, t_end_of(name, 3)))
    return rows


def scene_of(row: Row, boundary: str):
    """The row's scene with `boundary` (a scene with no walls or bodies keeps its own)."""
    default = cases.get(row.case, row.dim)
    row.dx = default.dx / row.refine
    if not default.tanks and not default.bodies:
        return cases.get(row.case, row.dim, dx=row.dx)
    return cases.get(row.case, row.dim, dx=row.dx, boundary=boundary)


def run_row(row: Row, backend: str, boundary: str, allowance_s: float) -> None:
    """Run one row to its end, its first fault or its wall-time allowance."""
    start = time.perf_counter()
    try:
        scene = scene_of(row, boundary)
        sim = twinsph.Simulation(scene, backend=backend,
                                 precision=row.precision if backend == "gpu" else None)
    except (ValueError, TypeError) as error:
        row.outcome, row.detail = "refused", str(error)
        return
    row.particles = sim.particle_counts["total"]
    chunk = row.t_end / 20
    try:
        while sim.t < row.t_end - 1e-12:
            sim.run(min(sim.t + chunk, row.t_end), progress=False)
            if time.perf_counter() - start > allowance_s and sim.t < row.t_end - 1e-12:
                row.outcome = "unfinished"
                row.detail = f"wall-time allowance {allowance_s:.0f} s spent"
                break
        else:
            row.outcome = "ran"
    except twinsph.SimulationFault as fault:
        row.outcome, row.detail = "fault", str(fault)
    finally:
        row.t_reached, row.steps = float(sim.t), int(sim.steps)
        row.lost = int(sim.backend.lost)
        row.wall_s = time.perf_counter() - start


def write(record: dict, rows: list[Row], out: Path) -> None:
    record["rows"] = [asdict(r) for r in rows]
    counts = {}
    for r in rows:
        counts[r.outcome] = counts.get(r.outcome, 0) + 1
    record["outcomes"] = counts
    temporary = out.with_suffix(out.suffix + ".tmp")
    temporary.write_text(json.dumps(record, indent=2))
    os.replace(temporary, out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="gpu",
                        choices=("gpu", "parallel", "reference"))
    parser.add_argument("--boundary", default="adami", choices=("repulsive", "dbc", "adami"))
    parser.add_argument("--dims", type=int, nargs="+", default=[2, 3], choices=(2, 3))
    parser.add_argument("--only", nargs="+", help="only these cases")
    parser.add_argument("--refines", type=float, nargs="+",
                        help="only the rows at these refinements (spacing = default / refine)")
    parser.add_argument("--precisions", nargs="+", choices=("float32", "float64"),
                        help="only the rows in these precisions")
    parser.add_argument("--budget-s", type=float, default=math.inf,
                        help="wall seconds for the whole call; rows not begun are 'not run'")
    parser.add_argument("--row-s", type=float, default=120.0,
                        help="wall seconds a row may take before it is left 'unfinished'")
    parser.add_argument("--t-end", type=float,
                        help="every row to this time instead (a quick check)")
    parser.add_argument("--dry-run", action="store_true", help="print the rows and estimates")
    parser.add_argument("--out", default="fault_matrix.json")
    args = parser.parse_args(argv)

    rows = [r for r in matrix(args.backend, tuple(args.dims))
            if (not args.only or r.case in args.only)
            and (not args.refines or r.refine in args.refines)
            and (not args.precisions or r.precision in args.precisions)]
    if args.t_end is not None:
        for row in rows:
            row.t_end = args.t_end
    for row in rows:
        try:  # particles and steps from the shapes alone, on any machine
            estimate = twinsph.Simulation.estimate(scene_of(row, args.boundary), row.t_end,
                                                   backend="reference")
            row.particles = estimate.particles
            row.particle_steps = estimate.particles * estimate.steps
        except (ValueError, TypeError) as error:
            row.outcome, row.detail = "refused", str(error)
    rows.sort(key=lambda r: r.particle_steps)
    if args.dry_run:
        for r in rows:
            print(f"{r.case:15} {r.dim}D x{r.refine:<4g} {r.precision:8} t_end {r.t_end:6.3g} s "
                  f"N {r.particles:>9} {r.particle_steps:.3g} particle-steps {r.detail[:60]}")
        print(f"{len(rows)} rows, {sum(r.particle_steps for r in rows):.3g} particle-steps")
        return 0
    record = run_record("fault_matrix", with_card=args.backend == "gpu")
    record.update({"backend": args.backend, "boundary": args.boundary,
                   "row_allowance_s": args.row_s, "budget_s": args.budget_s})
    out = Path(args.out)
    call_start = time.perf_counter()
    for row in rows:
        if row.outcome == "refused":
            continue
        left = args.budget_s - (time.perf_counter() - call_start)
        if left < min(10.0, args.row_s):
            break
        run_row(row, args.backend, args.boundary, min(args.row_s, left))
        print(f"{row.case:15} {row.dim}D x{row.refine:<4g} {row.precision:8} N {row.particles:>9}"
              f" {row.outcome:10} t {row.t_reached:.3g}/{row.t_end:.3g} s {row.wall_s:7.1f} s "
              f"lost {row.lost} {row.detail[:100]}", flush=True)
        write(record, rows, out)
    write(record, rows, out)
    print(json.dumps(record["outcomes"]))
    return 0 if not any(r.outcome == "fault" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
