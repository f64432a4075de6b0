"""The command line: `twinsph run CASE` runs a shipped scene, `twinsph cases` lists them,
`twinsph render OUT` draws a run's snapshots and animates them, `twinsph vtk OUT` writes
them as ParaView files.

Exit codes (EXIT_CODES): 0 done; 2 bad input (argument, parameter, backend, a scene too
large for the memory or too long without --allow-long, a damaged checkpoint or one that is
not of this case), shown as one line `twinsph: error: ...`; 3 the simulation stopped on a
fault (`SimulationFault`); 4 an output that cannot be written (the --out folder is a file,
has no write permission, is on a read-only filesystem, or the disk is full), one line naming
the path; 130 interrupted with Ctrl-C. Set TWINSPH_DEBUG=1 to see the traceback behind an
input or output error.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import os
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

from . import __version__
from .backends import BACKENDS, resolve_backend
from .faults import SimulationFault
from .parameters import ADVANCED
from .ranks.world import world_rank, world_size
from .scene import PARAMETER_DOCS

EXIT_INPUT, EXIT_FAULT, EXIT_OUTPUT, EXIT_INTERRUPTED = 2, 3, 4, 130
EXIT_CODES = (
    "exit codes: 0 done; 2 bad input (an argument or parameter, a scene too large for the "
    "memory or, without --allow-long, longer than 1e8 steps, a damaged checkpoint or one of "
    "another case); 3 the simulation stopped on a fault; 4 an output that cannot be written "
    "(--out is a file, not writable, on a read-only filesystem, or the disk is full); 130 "
    "interrupted (Ctrl-C). Errors are one line `twinsph: error: ...` (TWINSPH_DEBUG=1 shows "
    "the traceback)."
)

#: Time-series files a run may write beside run.json (see twinsph.output.RunWriter).
SERIES_FILES = ("front.csv", "bodies.npz", "gauges.csv")


class InputError(ValueError):
    """Bad command-line input, reported as one line with exit code 2."""


# --------------------------------------------------------------------- argument parsing
def parse_assignment(text: str) -> tuple[str, Any]:
    """'NAME=VALUE' -> (NAME, value): a Python literal when it parses as one, else the string.

    '0.05' -> 0.05, '(0,-9.81)' -> (0, -9.81), 'True' -> True, 'cubic' -> 'cubic'.
    """
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise InputError(f"--set {text!r} is not valid: expected NAME=VALUE, e.g. alpha=0.05")
    try:
        value = ast.literal_eval(raw.strip())
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        value = raw.strip()
    return name, value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not valid: expected a number > 0")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not valid: expected a number >= 0")
    return value


def _scheme_epilog() -> str:
    lines = []
    for heading, advanced in (("scheme parameters (these and the advanced ones below can be "
                               "given with --set NAME=VALUE):", False),
                              ("advanced scheme parameters (most scenes leave them at their "
                               "defaults):", True)):
        lines.append(heading)
        for name, doc in PARAMETER_DOCS.items():
            if (name in ADVANCED) == advanced:
                lines += textwrap.wrap(
                    f"{name}: {doc}", width=96, initial_indent="  ", subsequent_indent="      "
                )
    lines.append("the case's own parameters are listed by `twinsph cases`.")
    lines.append("")
    lines.append("restart (--restart PATH): the run goes on with the checkpoint's case, "
                 "dimension and parameters;")
    lines.append("  a CASE, --dim, --dx, --preset or --set that differs from them is an error. "
                 "What may change:")
    lines.append("  --t-end, --out, --output-interval, --checkpoint-interval, --backend, "
                 "--precision, --vtk, --render.")
    lines.append("")
    lines += textwrap.wrap(EXIT_CODES, width=96)
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="twinsph",
        description="Weakly compressible SPH: a serial Numba reference and a CuPy GPU mirror.",
        epilog=EXIT_CODES,
    )
    parser.add_argument("--version", action="version", version=f"twinsph {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = commands.add_parser(
        "run",
        help="run a shipped case",
        description="Run a shipped case and write its outputs.",
        epilog=_scheme_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("case", metavar="CASE", help="case name (see `twinsph cases`)")
    run.add_argument("--dim", type=int, choices=(2, 3),
                     help="2 or 3 (default 2, or the checkpoint's with --restart)")
    run.add_argument("--dx", type=_positive_float, help="particle spacing [m] (case default)")
    run.add_argument("--preset", help="one of the case's presets (see `twinsph cases`)")
    run.add_argument(
        "--t-end",
        type=_non_negative_float,
        metavar="T",
        help="simulated time [s] (default: the case's t_end)",
    )
    run.add_argument(
        "--backend",
        choices=BACKENDS,
        default="auto",
        help="auto (default: gpu when CuPy sees a device, else parallel), reference (Numba, "
        "one CPU thread: the oracle), parallel (the reference's stages on every CPU core, "
        "NUMBA_NUM_THREADS; identical results) or gpu (CuPy)",
    )
    run.add_argument(
        "--precision",
        choices=("float32", "float64"),
        help="float64 on the reference; float32 or float64 on the gpu",
    )
    run.add_argument(
        "--set",
        dest="assignments",
        metavar="NAME=VALUE",
        nargs="+",
        action="extend",
        default=[],
        help="override a case or scheme parameter, e.g. --set alpha=0.05 "
        "gravity=(0,-9.81); VALUE is a Python literal or else a string",
    )
    run.add_argument("--out", type=Path, help="output folder (default runs/CASE-<dim>d)")
    run.add_argument(
        "--output-interval",
        type=_positive_float,
        metavar="S",
        help="simulated seconds between snapshots (default t_end/20)",
    )
    run.add_argument(
        "--checkpoint-interval",
        type=_positive_float,
        metavar="S",
        help="simulated seconds between checkpoints (OUT/checkpoint.npz, written atomically; "
        "also written on Ctrl-C); default none",
    )
    run.add_argument(
        "--restart",
        type=Path,
        metavar="PATH",
        help="go on from a checkpoint written by an earlier run of this case (its case and "
        "parameters; only --t-end, outputs, backend and precision may change)",
    )
    run.add_argument(
        "--dry-run",
        action="store_true",
        help="print the estimate (particles, memory, steps, time range) and the plan, then "
        "stop without running or writing anything",
    )
    run.add_argument(
        "--allow-long",
        action="store_true",
        help="run even if t_end needs more than 1e8 steps (refused otherwise)",
    )
    run.add_argument(
        "--cuda-graphs",
        action="store_true",
        help="on the GPU, replay the steps of scenes under 5e5 particles from CUDA graphs "
        "(8-11%% faster on small scenes, the same results)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--vtk",
        action="store_true",
        help="also write each snapshot as ParaView .vtu and OUT/snapshots.pvd",
    )
    run.add_argument(
        "--render",
        action="store_true",
        help="find the free surface at each snapshot (on the run's backend), then draw the "
        "frames and the animation as `twinsph render OUT` does",
    )
    _picture_options(run)
    run.set_defaults(handler=command_run)

    render = commands.add_parser(
        "render",
        help="draw a run's snapshots and animate them",
        description="Draw every snapshot of a run in the poster's colours (inner fluid blue, "
        "free surface red, walls cyan, bodies pink) to OUT/frames/frame_NNNNN.png and "
        "animate them to OUT/animation.mp4 (or .gif). Surface flags come from the snapshots "
        "(`twinsph run --render`) or else are computed from the positions.",
    )
    render.add_argument("out", metavar="OUT", type=Path, help="a run's output folder")
    _picture_options(render)
    render.set_defaults(handler=command_render)

    vtk = commands.add_parser(
        "vtk",
        help="write a run's snapshots as ParaView files",
        description="Write a .vtu beside each snapshot .npz of a run and OUT/snapshots.pvd "
        "(open that in ParaView).",
    )
    vtk.add_argument("out", metavar="OUT", type=Path, help="a run's output folder")
    vtk.set_defaults(handler=command_vtk)

    cases = commands.add_parser(
        "cases",
        help="list the shipped cases",
        description="List the shipped cases, their parameters, presets and default simulated time.",
    )
    cases.add_argument("names", metavar="CASE", nargs="*", help="only these cases")
    cases.add_argument(
        "--dim", type=int, choices=(2, 3), default=2, help="show the 2D or 3D defaults"
    )
    cases.set_defaults(handler=command_cases)
    return parser


def _picture_options(parser: argparse.ArgumentParser) -> None:
    """The options of `twinsph render`, also taken by `twinsph run --render`."""
    parser.add_argument(
        "--color-by",
        choices=("pressure", "speed"),
        help="colour the fluid by this field instead of inner/surface",
    )
    parser.add_argument(
        "--view",
        choices=("auto", "slice", "perspective"),
        default="auto",
        help="3D scenes: the slice through the middle across z (auto) or a perspective",
    )
    parser.add_argument(
        "--format",
        dest="animation_format",
        choices=("auto", "mp4", "gif", "none"),
        default="auto",
        help="animation: mp4 (imageio-ffmpeg), gif, auto (mp4, else gif) or none",
    )
    parser.add_argument(
        "--fps", type=_positive_float, default=10.0, help="animation frames per second"
    )
    parser.add_argument(
        "--dpi", type=int, default=100, help="frame resolution, pixels per inch (default 100)"
    )


# --------------------------------------------------------------------- twinsph cases
def _case_names() -> list[str]:
    from . import cases

    return list(cases.names())


def _check_case(name: str) -> None:
    known = _case_names()
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InputError(f"case={name!r} is not valid{hint}: expected one of " + ", ".join(known))


def _format_value(value: Any) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{k}={v!r}" for k, v in value.items()) or "-"
    return repr(value)


def describe_case(info) -> str:
    """A case's `info` as text: summary, defaults (t_end, dx), parameters, presets, scheme."""
    lines = [f"{info.name}: {info.summary}"]
    defaults = [f"t_end {info.t_end:g} s"]
    if getattr(info, "dx", None) is not None:
        rule = getattr(info, "dx_rule", "")
        defaults.append(f"dx {info.dx:g} m" + (f" ({rule})" if rule else ""))
    if getattr(info, "c0", None) is not None:
        defaults.append(f"c0 {info.c0:.4g} m/s")
    lines.append("  default " + ", ".join(defaults))
    if info.parameters:
        lines.append("  parameters (--set NAME=VALUE):")
        width = max(len(name) for name in info.parameters)
        for name, (default, doc) in info.parameters.items():
            lines.append(f"    {name:<{width}}  {default!r:<12}  {doc}")
    if info.presets:
        lines.append("  presets (--preset NAME):")
        for name, preset in info.presets.items():
            lines.append(f"    {name}: {_format_value(preset)}")
    if info.scheme:
        lines.append(f"  scheme settings: {_format_value(info.scheme)}")
    if getattr(info, "sources", None):
        lines.append("  sources: " + "; ".join(info.sources))
    return "\n".join(lines)


def command_cases(args: argparse.Namespace) -> int:
    from . import cases

    for name in args.names:
        _check_case(name)
    names = args.names or _case_names()
    print(f"cases ({args.dim}D defaults; `twinsph run CASE --dim {args.dim}`):\n")
    print("\n\n".join(describe_case(cases.info(name, dim=args.dim)) for name in names))
    return 0


def default_t_end(name: str, dim: int, given: dict[str, Any]) -> float:
    """The case's suggested simulated time [s] for these parameters."""
    from . import cases

    return float(cases.suggested_t_end(name, dim, **given))


def case_gauges(name: str, dim: int, given: dict[str, Any]):
    """The case's own gauges (`twinsph.cases.gauges`; gauges.csv), or None."""
    from . import cases

    return cases.gauges(name, dim, **given)


# --------------------------------------------------------------------- twinsph run
def case_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """The parameters given for the case: dx, preset and each --set, in that order."""
    given: dict[str, Any] = {}
    if args.dx is not None:
        given["dx"] = args.dx
    if args.preset is not None:
        given["preset"] = args.preset
    for text in args.assignments:
        name, value = parse_assignment(text)
        if name == "dim":
            raise InputError("--set dim=... is not valid: give the dimension with --dim 2|3")
        if name in given:
            raise InputError(
                f"{name} is given twice ({given[name]!r} and {value!r}): give each parameter once"
            )
        given[name] = value
    return given


def remove_stale_outputs(out: Path) -> list[Path]:
    """Delete what an earlier run left in `out` that the new run.json does not list.

    Runs after the new run.json is written, so a run that fails to start leaves the earlier
    run whole. Returns the removed paths.
    """
    try:
        record = json.loads((out / "run.json").read_text())
        keep = {out / s["file"] for s in record["snapshots"]}
        keep |= {out / f for f in record["series"].values()}
    except (OSError, ValueError, KeyError, TypeError):
        return []
    if world_rank() != 0:  # under mpiexec, rank 0 owns the folder (twinsph/ranks/output.py)
        return []
    keep |= {out / s["vtk"] for s in record["snapshots"] if "vtk" in s}
    keep |= {out / p for s in record["snapshots"] for p in s.get("vtk_pieces", ())}
    candidates = sorted((out / "snapshots").glob("snap_*.npz"))
    candidates += sorted((out / "snapshots").glob("snap_*.vtu"))
    candidates += sorted((out / "snapshots").glob("snap_*.pvtu"))
    candidates += [out / f for f in SERIES_FILES + ("snapshots.pvd",) if (out / f).exists()]
    # pictures of an earlier run (twinsph render writes them after the run)
    candidates += sorted((out / "frames").glob("frame_*.png"))
    candidates += [out / f for f in ("animation.mp4", "animation.gif") if (out / f).exists()]
    stale = [path for path in candidates if path not in keep]
    for path in stale:
        path.unlink(missing_ok=True)
    if stale:
        print(f"removed {len(stale)} files an earlier run left in {out}")
    return stale


def _report_partial_run(out: Path, started: float) -> None:
    """After a fault or Ctrl-C: say whether this run left a record, and tidy the folder."""
    record = out / "run.json"
    if record.exists() and record.stat().st_mtime >= started - 1.0:
        remove_stale_outputs(out)
        print(
            f"twinsph: the outputs so far are in {out} (run.json says where it stopped)",
            file=sys.stderr,
        )
    else:
        print(
            "twinsph: it stopped before the time loop began; nothing was written", file=sys.stderr
        )


def _preview(scene, backend: str) -> tuple[str, str, int, dict, str]:
    """What `simulate` will run, for printing before it starts: backend, why, plan, counts."""
    from .geometry import build_particles
    from .particles import BODY, FLUID, WALL
    from .plan import make_plan

    name, reason = resolve_backend(backend)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    plan = make_plan(params, particles)
    counts = {
        k: int((particles.kind == code).sum())
        for k, code in (("fluid", FLUID), ("wall", WALL), ("body", BODY))
    }
    return name, reason, particles.n, counts, plan.describe()


def summary(result, out: Path) -> str:
    """The end-of-run report: steps, simulated and wall time, cost per particle-step (this
    run's own steps and wall time, less the compilation), compile time, stages."""
    n = result.particle_counts.get("total", len(result.x))
    steps_run = result.steps if result.steps_run is None else result.steps_run
    ns = result.ns_per_particle_step
    if ns is None:
        ns = 1e9 * result.wall_time / max(1, steps_run) / max(1, n)
    restarted = f" ({steps_run} in this run)" if steps_run != result.steps else ""
    lines = [
        f"done: {result.steps} steps{restarted}, simulated time {result.t:.6g} s, "
        f"wall time {result.wall_time:.3g} s, {ns:.4g} ns per particle-step "
        f"({n} particles, {result.backend}, {result.precision})",
        f"compile time {result.compile_time:.3g} s (first call of each stage less a typical "
        "call; not in the stage times)",
    ]
    if result.lost:
        lines.append(f"particles lost (left the domain): {result.lost}")
    total = sum(result.stage_times.values())
    lines.append("stage times:")
    for stage, seconds in result.stage_times.items():
        if stage in result.plan.stages:
            share = 100.0 * seconds / total if total > 0 else 0.0
            lines.append(f"  {stage:<26} {seconds:9.3f} s  {share:5.1f} %")
    lines.append(f"run record: {out / 'run.json'}")
    return "\n".join(lines)


def _restart_arguments(args: argparse.Namespace, given: dict[str, Any]):
    """With --restart: (dim, case parameters, backend) of the checkpoint, the command line's
    parameters merged over its; a case or parameter that differs from the checkpoint's is an
    InputError."""
    from .checkpoint import read_checkpoint

    saved = read_checkpoint(args.restart)  # ValueError (exit 2) for a damaged one
    meta = saved["meta"]
    path = str(args.restart)
    if meta.get("case") is not None and meta["case"] != args.case:
        raise InputError(f"--restart {path!r} is not valid for case {args.case!r}: the "
                         f"checkpoint is of case {meta['case']!r}")
    dim = saved["params"].dim
    if args.dim is not None and args.dim != dim:
        raise InputError(f"--dim {args.dim} is not valid with --restart {path!r}: the "
                         f"checkpoint is {dim}D")
    saved_given = meta.get("case_parameters") or {}
    for name, value in given.items():
        if name in saved_given and json.dumps(saved_given[name]) != json.dumps(value):
            raise InputError(
                f"{name}={value!r} is not valid with --restart {path!r}: the checkpoint's run "
                f"had {name}={saved_given[name]!r}; a restart goes on with the checkpoint's "
                "parameters (only --t-end, outputs, backend and precision may change)")
    return dim, {**saved_given, **given}, meta["backend"]


def _build_scene(name: str, dim: int, given: dict[str, Any]):
    """The case's scene; a value of the wrong type (a TypeError, OverflowError or
    ZeroDivisionError inside the case) is an InputError naming the parameters given."""
    from . import cases

    try:
        return cases.get(name, dim=dim, **given)
    except (TypeError, OverflowError, ZeroDivisionError, AttributeError) as error:
        shown = ", ".join(f"{k}={v!r}" for k, v in given.items()) or "the defaults"
        raise InputError(f"the parameters of case {name!r} ({shown}) are not valid: "
                         f"{type(error).__name__}: {error}") from None


def command_run(args: argparse.Namespace) -> int:
    from .driver import Simulation, simulate
    from .estimate import check_estimate

    _check_case(args.case)
    given = case_arguments(args)
    dim = args.dim or 2
    backend = args.backend
    if args.restart is not None:
        dim, given, saved_backend = _restart_arguments(args, given)
        if backend == "auto":  # a restart goes on where it was saved (simulate's rule)
            backend = saved_backend
    scene = _build_scene(args.case, dim, given)
    gauges = case_gauges(args.case, dim, given)
    t_end = args.t_end if args.t_end is not None else default_t_end(args.case, dim, given)
    out = args.out if args.out is not None else Path("runs") / f"{args.case}-{dim}d"

    if args.restart is not None:
        print(f"restarting from {args.restart}")
    estimate = Simulation.estimate(scene, t_end, backend=backend, precision=args.precision)
    print(estimate.describe())
    sys.stdout.flush()
    if args.restart is None:  # a restart's steps are counted from its checkpoint's dt
        check_estimate(estimate, allow_long=args.allow_long)
    runs_on, reason, n, counts, plan = _preview(scene, backend)
    print(
        f"case {args.case}, {dim}D, dx = {scene.dx:g} m, t_end = {t_end:g} s, "
        f"{n} particles ({counts['fluid']} fluid, {counts['wall']} wall, "
        f"{counts['body']} body)"
    )
    print(f"backend: {runs_on} ({reason})")
    print(plan)
    if args.dry_run:
        print(f"dry run: nothing run, nothing written (output would be {out})")
        return 0
    print(f"output: {out}")
    sys.stdout.flush()
    started = time.time()
    try:
        result = simulate(
            scene,
            backend=backend,
            t_end=t_end,
            precision=args.precision,
            out=out,
            progress=not args.no_progress,
            output_interval=args.output_interval,
            case=args.case,
            case_params=given,
            gauges=gauges,
            checkpoint_interval=args.checkpoint_interval,
            restart=args.restart,
            vtk=args.vtk,
            surface=args.render,
            allow_long=args.allow_long,
            cuda_graphs=args.cuda_graphs,
        )
    except SimulationFault as fault:
        print(f"twinsph: {fault}", file=sys.stderr)
        _report_partial_run(out, started)
        return EXIT_FAULT
    except KeyboardInterrupt:
        print("\ntwinsph: interrupted", file=sys.stderr)
        _report_partial_run(out, started)
        return EXIT_INTERRUPTED
    remove_stale_outputs(out)
    print(summary(result, out))
    if args.vtk:
        print(f"ParaView: {out / 'snapshots.pvd'}")
    if args.render and world_rank() == 0:
        render_pictures(out, args)
    return 0


# --------------------------------------------------------------------- twinsph render, vtk
def render_pictures(out: Path, args: argparse.Namespace) -> None:
    """Draw and animate the run in `out` with the picture options in `args`; report."""
    from .render import render_run

    fmt = None if args.animation_format == "none" else args.animation_format
    result = render_run(out, color_by=args.color_by, view=args.view, fmt=fmt, fps=args.fps,
                        dpi=args.dpi)
    source = {
        "snapshots": "stored in the snapshots by the run's backend",
        "positions": "computed from the snapshot positions (reference find_surface)",
    }.get(result.surface_source, result.surface_source)
    print(f"drew {result.count} frames in {result.frames[0].parent} (surface flags {source})")
    if result.animation is not None:
        print(f"animation: {result.animation}")


def command_render(args: argparse.Namespace) -> int:
    render_pictures(args.out, args)
    return 0


def command_vtk(args: argparse.Namespace) -> int:
    from .paraview import convert_run

    pvd, written = convert_run(args.out)
    print(f"wrote {len(written)} .vtu files in {written[0].parent}; open {pvd} in ParaView")
    return 0


# --------------------------------------------------------------------- entry point
def main(argv: list[str] | None = None) -> int:
    """Run the command line with `argv` (default sys.argv[1:]); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage error (code 2)
        return int(stop.code or 0)
    if world_size() > 1:  # under mpiexec: rank 0 speaks, a failing rank stops them all
        from .ranks.world import on_every_rank

        return on_every_rank(_handle, args, agreed=(0, EXIT_FAULT))
    return _handle(args)


def _handle(args: argparse.Namespace) -> int:
    """The subcommand's handler; its errors as one line and an exit code."""
    try:
        return args.handler(args)
    except ValueError as error:  # bad input: a case or scheme parameter, the backend
        if os.environ.get("TWINSPH_DEBUG"):
            raise
        print(f"twinsph: error: {error}", file=sys.stderr)
        return EXIT_INPUT
    except ArithmeticError as error:  # a value out of the range the scheme can compute
        if os.environ.get("TWINSPH_DEBUG"):
            raise
        given = " ".join(getattr(args, "assignments", []) or []) or "none given"
        print(f"twinsph: error: the scene's parameters are out of the range the scheme can "
              f"compute ({type(error).__name__}: {error}); --set values: {given}",
              file=sys.stderr)
        return EXIT_INPUT
    except MemoryError as error:  # what the estimate did not foresee
        if os.environ.get("TWINSPH_DEBUG"):
            raise
        print(f"twinsph: error: out of memory ({error or 'MemoryError'}): use a larger dx "
              "(fewer particles) or a smaller domain", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("\ntwinsph: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `twinsph cases | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except OSError as error:  # an output that cannot be written: one line naming the path
        if os.environ.get("TWINSPH_DEBUG"):
            raise
        print(f"twinsph: error: {describe_os_error(error)}", file=sys.stderr)
        return EXIT_OUTPUT


def describe_os_error(error: OSError) -> str:
    """One line for an OSError: the path, then what went wrong."""
    what = error.strerror or str(error) or type(error).__name__
    if error.filename is None:
        return f"cannot write the outputs: {what} ({type(error).__name__})"
    path = str(error.filename)
    if isinstance(error, NotADirectoryError):
        return f"cannot write to {path!r}: {what} (give --out a folder)"
    return f"cannot write {path!r}: {what} ({type(error).__name__})"


if __name__ == "__main__":
    sys.exit(main())
