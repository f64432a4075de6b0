"""Stability stress tests (issue 4): runs that look for where the scheme breaks.

    python -m benchmarks.stress [--backend reference|gpu] [--quick] [--only NAME ...]
        [--dry-run] [--out benchmarks/results]

Each run is a row (case, setting, how far it ran, largest |rho/rho0 - 1|, energy drift,
particles lost, verdict) in benchmarks/results/stress-<backend>-<date>.md and .json. A run
that stops on a fault (`twinsph.SimulationFault`) is a row with verdict 'blew up' and the
fault's message; the command goes on. Groups (`--only`):

- hydrostatic-long: still water H = 0.5 m for 20 s (quick: 2 s);
- dam-break-long: the n^2 = 2 column to t sqrt(g/H) = 25, H = 2a the column height, through
  the impact, the overturning wave and the sloshing (quick: 5);
- cfl: CFL sweep per integrator on the dam break to t sqrt(g/H) = 5; the largest CFL up to
  which every run was stable is stated per integrator;
- perturbed: lattices displaced at random by up to eps dx per axis (seeded): Taylor-Green
  (eps 0.1, 0.25, 0.5) and the hydrostatic tank (eps 0.2, started at rho0);
- fast-entry: the cylinder entering at 10 and 20 m/s, c0 = 10 V0 from u_ref = V0;
- density-ratio: the cylinder of density 0.1 and 10 times the water's;
- precision: float32 against float64 over the long runs (GPU only; on the reference a row
  says it was skipped and why).

Verdicts: 'blew up' (a fault stopped it), 'marginal' (ran, but |rho/rho0 - 1| > 0.1 or the
energy rose above its start by more than 10% of the scale), 'stable' otherwise. The energy
counts the repulsive boundary force's potential (`benchmarks.monitor`): without it the fast
entries, whose first fluid layer starts inside the walls' range, showed the walls' push at
the start as a gain of 48-87% of the scale (a tank with no body gained as much).
Resolutions are coarse (dx = a/10, H/10, D/10): these are stability runs, not accuracy runs.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

import twinsph
from benchmarks.cost import estimate_run
from benchmarks.monitor import StabilityMonitor
from twinsph import cases
from twinsph.output import git_commit
from twinsph.recorder import Recorder

ROOT = Path(__file__).resolve().parent.parent
G = 9.81
DENSITY_LIMIT = 0.1  # |rho/rho0 - 1| above this: 'marginal' (weak compressibility assumes ~1%)
ENERGY_GAIN_LIMIT = 0.1  # energy above its start by more than this fraction of the scale
CFL_VALUES = (0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)
CFL_VALUES_QUICK = (0.2, 0.5, 1.0)
A = 0.146  # dam-break column width [m] (Koshizuka & Oka)


@dataclass
class StressSpec:
    """One stress run: the scene to build, how long, and which rows it belongs to."""

    group: str
    case: str
    setting: str
    build: object  # () -> Scene
    t_end: float
    time_scale: float = 1.0  # [s]: 'how far' is also given as t / time_scale
    time_label: str = "t"
    probes: tuple = ()
    precision: str | None = None


@dataclass
class StressRow:
    group: str
    case: str
    setting: str
    backend: str
    precision: str
    t_end: float
    t_reached: float = 0.0
    steps: int = 0
    particles: int = 0
    max_density_deviation: float = math.nan
    energy_drift: float = math.nan
    energy_gain_max: float = math.nan
    lost: int = 0
    verdict: str = ""
    fault: str = ""
    wall_time: float = math.nan
    time_scale: float = 1.0
    time_label: str = "t"
    probes: list = field(default_factory=list)


def verdict(row: StressRow) -> str:
    if row.fault:
        return "blew up"
    if not (row.max_density_deviation <= DENSITY_LIMIT):
        return "marginal (density)"
    if row.energy_gain_max > ENERGY_GAIN_LIMIT:
        return "marginal (energy grew)"
    return "stable"


def run_stress(spec: StressSpec, backend: str, precision: str | None = None) -> StressRow:
    """Run one spec; a fault ends the run and becomes the row's verdict, never an error."""
    precision = precision or spec.precision or ("float64" if backend == "reference"
                                                else "float32")
    row = StressRow(spec.group, spec.case, spec.setting, backend, precision, spec.t_end,
                    time_scale=spec.time_scale, time_label=spec.time_label)
    monitor = StabilityMonitor(pressure_points=spec.probes)
    sim = None
    start = time.perf_counter()
    try:
        sim = twinsph.Simulation(spec.build(), backend=backend, precision=precision)
        row.particles = sim.particle_counts["total"]
        recorder = Recorder(sim, sample_interval=spec.t_end / 200)
        recorder.gauges = monitor
        start = time.perf_counter()
        sim.run(spec.t_end, recorder=recorder, progress=False)
    except twinsph.SimulationFault as fault:
        row.fault = str(fault)
    row.wall_time = time.perf_counter() - start
    summary = monitor.summary()
    row.t_reached = sim.t if sim is not None else 0.0
    row.steps = sim.steps if sim is not None else 0
    row.max_density_deviation = summary["max_density_deviation"]
    row.energy_drift, row.energy_gain_max = summary["energy_drift"], summary["energy_gain_max"]
    row.lost, row.probes = summary["lost"], summary["probes"]
    if sim is not None:
        row.lost = int(getattr(sim.backend, "lost", row.lost))
    row.verdict = verdict(row)
    return row


# --------------------------------------------------------------------------- the runs
def _dam_break(dx_over: int = 10, **scheme):
    return lambda: cases.get("dam-break", dim=2, preset="martin-moyce", dx=A / dx_over, **scheme)


def _hydrostatic(depth: float = 0.5, resolution: int = 10, **scheme):
    return lambda: cases.get("hydrostatic", dim=2, water_depth=depth, dx=depth / resolution,
                             **scheme)


def perturbed_lattice(x: np.ndarray, eps: float, dx: float, seed: int = 4) -> np.ndarray:
    """x displaced by a uniform random vector in [-eps dx, eps dx]^d (seeded)."""
    rng = np.random.default_rng(seed)
    return x + rng.uniform(-eps * dx, eps * dx, size=x.shape)


def _perturbed_taylor_green(eps: float, resolution: int = 20):
    def build():
        from twinsph.cases import taylor_green as tg
        from twinsph.geometry import lattice_points

        dx = 1.0 / resolution
        scene = cases.get("taylor-green", dim=2, dx=dx)
        x = perturbed_lattice(lattice_points((0.0, 0.0), (1.0, 1.0), dx), eps, dx) % 1.0
        p = {"velocity": 1.0, "length": 1.0}
        scene.fluid_particles.clear()
        scene.add_fluid_particles(x, tg.velocity_field(x, p))
        return scene
    return build


def _perturbed_tank(eps: float, depth: float = 0.5, resolution: int = 10):
    def build():
        from twinsph.geometry import lattice_points

        dx = depth / resolution
        scene = twinsph.Scene(2, dx)
        width = 2.0 * depth
        x = perturbed_lattice(lattice_points((0.0, 0.0), (width, depth), dx), eps, dx)
        scene.add_fluid_particles(x, np.zeros_like(x))
        scene.add_tank((0.0, 0.0), (width, 1.5 * depth))
        return scene
    return build


def _water_entry(speed: float = 2.955, density: float = 500.0, resolution: int = 10):
    return lambda: cases.get("water-entry", dim=2, dx=0.11 / resolution, entry_speed=speed,
                             body_density=density)


def specs(quick: bool = False) -> list[StressSpec]:
    """Every stress run, in the order of the table."""
    H_db = 2 * A
    t_db = math.sqrt(H_db / G)
    out = []
    hydro_t = 2.0 if quick else 20.0
    out.append(StressSpec("hydrostatic-long", "hydrostatic", "H = 0.5 m, dx = H/10, case defaults",
                          _hydrostatic(), hydro_t, probes=((0.5, 0.0),)))
    db_T = 5.0 if quick else 25.0
    out.append(StressSpec("dam-break-long", "dam-break", "n^2 = 2, a = 0.146 m, dx = a/10",
                          _dam_break(), db_T * t_db, t_db, "t sqrt(g/H)"))
    for integrator in ("verlet", "predictor-corrector"):
        for cfl in CFL_VALUES_QUICK if quick else CFL_VALUES:
            out.append(StressSpec("cfl", "dam-break", f"{integrator}, CFL {cfl:g}",
                                  _dam_break(cfl=cfl, integrator=integrator), 5.0 * t_db, t_db,
                                  "t sqrt(g/H)"))
    for eps in (0.1, 0.25, 0.5):
        out.append(StressSpec("perturbed", "taylor-green", f"L/dx = 20, eps = {eps:g} dx",
                              _perturbed_taylor_green(eps), 0.5 if quick else 1.0))
    out.append(StressSpec("perturbed", "hydrostatic", "H = 0.5 m, dx = H/10, eps = 0.2 dx, "
                          "started at rho0", _perturbed_tank(0.2), 0.5 if quick else 2.0,
                          probes=((0.5, 0.0),)))
    D = 0.11
    for speed in (10.0, 20.0):
        out.append(StressSpec("fast-entry", "water-entry", f"V0 = {speed:g} m/s, c0 = 10 V0, "
                              "D/10", _water_entry(speed), (1.5 if quick else 3.0) * D / speed,
                              math.sqrt(D / G), "t sqrt(g/D)"))
    for ratio in (0.1, 10.0):
        out.append(StressSpec("density-ratio", "water-entry", f"body density {ratio:g} x "
                              "water, V0 = 2.955 m/s, D/10", _water_entry(density=1000 * ratio),
                              0.1 if quick else 0.3, math.sqrt(D / G), "t sqrt(g/D)"))
    return out


# --------------------------------------------------------------------------- summaries
def largest_stable_cfl(rows: list[StressRow]) -> dict[str, float]:
    """Per integrator: the largest CFL up to which every CFL tried was 'stable'."""
    out = {}
    for integrator in ("verlet", "predictor-corrector"):
        tried = sorted((float(r.setting.rsplit("CFL ", 1)[1]), r.verdict) for r in rows
                       if r.group == "cfl" and r.setting.startswith(integrator + ","))
        best = math.nan
        for cfl, v in tried:
            if v != "stable":
                break
            best = cfl
        if tried:
            out[integrator] = best
    return out


def precision_rows(rows: list[StressRow], f64_rows: list[StressRow], backend: str) -> list[dict]:
    """float32 against float64 on the long runs: energy and probe differences at the end."""
    if backend == "reference":
        return [{"case": "float32 vs float64", "setting": "long runs", "verdict":
                 "skipped: the reference backend runs float64 only (run with --backend gpu)"}]
    out = []
    for r64 in f64_rows:
        r32 = next((r for r in rows if r.setting == r64.setting and r.precision == "float32"),
                   None)
        if r32 is None:
            continue
        item = {"case": f"float32 vs float64: {r64.case}", "setting": r64.setting,
                "t reached (f32, f64)": (r32.t_reached, r64.t_reached),
                "energy drift (f32, f64)": (r32.energy_drift, r64.energy_drift),
                "max |rho/rho0-1| (f32, f64)": (r32.max_density_deviation,
                                               r64.max_density_deviation)}
        diff = abs(r32.energy_drift - r64.energy_drift)
        item["energy drift difference"] = diff
        if r32.probes and r64.probes:
            rho_g_h = 1000.0 * G * 0.5
            item["bottom pressure difference / (rho0 g H)"] = abs(r32.probes[0]
                                                                  - r64.probes[0]) / rho_g_h
        close = diff < 0.01 and item.get("bottom pressure difference / (rho0 g H)", 0) < 0.01
        item["verdict"] = "agree (within 1%)" if close else "differ by more than 1%"
        if r32.fault or r64.fault:
            item["verdict"] = "one of them blew up"
        out.append(item)
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.3g}"
    if isinstance(v, tuple):
        return ", ".join(_fmt(x) for x in v)
    return str(v)


def write_report(rows, extra, cfl, out_dir: Path, backend: str, command: str,
                 device: str) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = out_dir / f"stress-{backend}-{_dt.date.today().isoformat()}"
    lines = [f"# Stability stress tests ({backend})", "",
             f"Command: `{command}`  ", f"Date: {_dt.date.today().isoformat()}; git commit "
             f"{git_commit()}; device: {device}.  ",
             "Energy drift: (E_end - E_0) / scale, E the fluid and body particles' kinetic, "
             "potential and Tait internal energy and the repulsive walls' potential, scale "
             "max(initial potential energy above the lowest fluid particle, initial kinetic "
             "energy); artificial viscosity "
             "dissipates, so a fall is expected where the water moves. Gain: the largest "
             "E(t) - E_0 over the scale. Verdicts: 'blew up' (fault), 'marginal' "
             f"(|rho/rho0 - 1| > {DENSITY_LIMIT} or gain > {ENERGY_GAIN_LIMIT}), 'stable'.", "",
             "| case | setting | precision | how far it ran | max abs(rho/rho0 - 1) "
             "| energy drift | energy gain | particles lost | verdict | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        far = f"t = {r.t_reached:.4g} s of {r.t_end:.4g}"
        if r.time_label != "t":
            far += f" ({r.time_label} = {r.t_reached / r.time_scale:.3g})"
        v = r.verdict + (f": {r.fault}" if r.fault else "")
        lines.append(f"| {r.case} | {r.setting} | {r.precision} | {far} | "
                     f"{_fmt(r.max_density_deviation)} | {_fmt(r.energy_drift)} | "
                     f"{_fmt(r.energy_gain_max)} | {r.lost} | {v} | {_fmt(r.wall_time)} |")
    if cfl:
        tried = sorted({float(r.setting.rsplit("CFL ", 1)[1]) for r in rows if r.group == "cfl"})
        lines += ["", "Largest stable CFL (dam break to t sqrt(g/H) = 5, every smaller CFL "
                  f"tried also stable; tried {', '.join(f'{c:g}' for c in tried)}, and the "
                  "scene accepts CFL <= 1): "
                  + "; ".join(f"{k} {_fmt(v)}" for k, v in cfl.items())]
    if extra:
        lines += ["", "float32 against float64:", ""]
        for item in extra:
            lines.append("- " + "; ".join(f"{k}: {_fmt(v)}" for k, v in item.items()))
    stem.with_suffix(".md").write_text("\n".join(lines) + "\n")
    stem.with_suffix(".json").write_text(json.dumps(
        {"command": command, "date": _dt.date.today().isoformat(), "commit": git_commit(),
         "backend": backend, "device": device, "rows": [asdict(r) for r in rows],
         "largest_stable_cfl": cfl, "precision": extra}, indent=1))
    return stem


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.stress",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--backend", choices=("reference", "gpu"), default="reference")
    parser.add_argument("--quick", action="store_true", help="short versions of every run")
    parser.add_argument("--only", nargs="+", help="groups to run (default all)")
    parser.add_argument("--dry-run", action="store_true", help="print the runs and their cost")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = parser.parse_args(argv)
    command = "python -m benchmarks.stress " + " ".join(argv if argv is not None
                                                        else sys.argv[1:])
    todo = specs(args.quick)
    groups = sorted({s.group for s in todo} | {"precision"})
    if args.only:
        bad = [g for g in args.only if g not in groups]
        if bad:
            parser.error(f"--only={bad[0]!r} is not valid: expected one of {', '.join(groups)}")
        wanted = set(args.only) | ({"hydrostatic-long", "dam-break-long"}
                                   if "precision" in args.only else set())
        todo = [s for s in todo if s.group in wanted]
    long_runs = [s for s in todo if s.group in ("hydrostatic-long", "dam-break-long")]
    want_f64 = args.backend == "gpu" and (not args.only or "precision" in args.only)
    f64 = [StressSpec(**{**asdict_spec(s), "precision": "float64"}) for s in long_runs] \
        if want_f64 else []
    if args.dry_run:
        total = 0.0
        for s in todo + f64:
            prec = s.precision or ("float64" if args.backend == "reference" else "float32")
            est = estimate_run(s.build(), s.t_end, args.backend, prec, samples=200)
            total += est.seconds
            print(f"{s.group:16s} {s.case:12s} {s.setting:45s} {prec}: {est.particles} "
                  f"particles, ~{est.steps} steps, ~{est.seconds:.0f} s")
        print(f"~{total:.0f} s in all on {args.backend}")
        return 0
    rows, f64_rows, device = [], [], ""
    for s in todo + f64:
        row = run_stress(s, args.backend)
        (f64_rows if s in f64 else rows).append(row)
        print(f"{s.group:16s} {s.setting:45s} {row.precision}: t = {row.t_reached:.4g}/"
              f"{s.t_end:.4g} s, max|drho| {row.max_density_deviation:.3g}, energy drift "
              f"{row.energy_drift:.3g}, lost {row.lost}: {row.verdict} "
              f"({row.wall_time:.1f} s){' ' + row.fault if row.fault else ''}", flush=True)
    if not device:
        device = "CPU, one thread (Numba)" if args.backend == "reference" else "GPU"
        try:
            if args.backend == "gpu":
                from twinsph.backends import gpu_available

                device = gpu_available()[1]
        except Exception:  # noqa: BLE001 - the device name is only for the report
            pass
    extra = precision_rows(rows, f64_rows, args.backend) \
        if (not args.only or "precision" in args.only) else []
    stem = write_report(rows + f64_rows, extra, largest_stable_cfl(rows), Path(args.out),
                        args.backend, command, device)
    print(f"wrote {stem}.md and {stem}.json")
    return 0


def asdict_spec(spec: StressSpec) -> dict:
    return {k: getattr(spec, k) for k in spec.__dataclass_fields__}


if __name__ == "__main__":
    sys.exit(main())
