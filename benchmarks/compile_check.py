"""Compile every stage of the GPU backend with nvcc, for every configuration the cases use,
and report each kernel's registers, stack frame and spills (no card needed, only nvcc).

    python -m benchmarks.compile_check                 # all cases, both precisions
    python -m benchmarks.compile_check --arch sm_90 --out benchmarks/results/local/regs.json

CuPy compiles the same sources with NVRTC on the device (gpu/modules.py); nvcc here is a
stand-in that catches what does not compile and shows the register count, which sets how
many threads a multiprocessor keeps resident. Each configuration is the scene's switches
(gpu/modules.py `scene_config`), with the mass and frame layouts the scene allows and, for
the force and density stages, also without them (the general layout).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .record import run_record, write_record

CASES = [("dam-break", 2), ("dam-break", 3), ("dam-break-body", 2), ("dam-break-body", 3),
         ("water-entry", 3), ("hydrostatic", 2), ("taylor-green", 2), ("taylor-green", 3)]
SETTINGS = [{}, {"integrator": "verlet-dualsphysics"}, {"integrator": "predictor-corrector"},
            {"boundary": "dbc"}, {"boundary": "dbc", "integrator": "verlet-dualsphysics"}]
_ENTRY = re.compile(r"Compiling entry function '(\w+)'")
_FRAME = re.compile(r"(\d+) bytes stack frame, (\d+) bytes spill stores, (\d+) bytes spill loads")
_REGISTERS = re.compile(r"Used (\d+) registers")


def configurations():
    """(case, dim, settings, precision, stage, nvcc options) of every distinct build."""
    from twinsph import cases
    from twinsph.geometry import build_particles
    from twinsph.gpu.layout import first_boundary_id, kind_masses
    from twinsph.gpu.modules import scene_config
    from twinsph.gpu.surface import surface_options
    from twinsph.plan import make_plan

    seen = set()
    for name, dim in CASES:
        for settings in SETTINGS:
            scene = cases.get(name, dim, **settings)
            try:
                params = scene.resolve()
            except ValueError:  # a combination the scene refuses (e.g. dbc with periodic)
                continue
            particles, _ = build_particles(scene, params)
            plan = make_plan(params, particles)
            layouts = {(kind_masses(particles) is not None,
                        first_boundary_id(particles.kind) is not None), (False, False)}
            for precision in ("float32", "float64"):
                for uniform_mass, frames_by_id in sorted(layouts):
                    config = scene_config(params, plan, precision, uniform_mass, frames_by_id)
                    stages = ["table", "density", "force", "advect", "surface"]
                    if plan.has_bodies:
                        stages.append("body")
                    for stage in stages:
                        options = (surface_options(config) if stage == "surface"
                                   else config.options(stage))
                        if (stage, options) not in seen:
                            seen.add((stage, options))
                            yield name, dim, settings, precision, stage, options


def compile_stage(stage: str, options: tuple[str, ...], arch: str, folder: Path) -> dict:
    """nvcc -cubin of one stage: {kernel: {registers, stack, spill_stores, spill_loads}}."""
    from twinsph.gpu.modules import source

    path = folder / f"{stage}.cu"
    path.write_text(source(stage))
    result = subprocess.run(["nvcc", f"-arch={arch}", "-cubin", "-o", str(folder / "out.cubin"),
                             *options, "-Xptxas", "-v", str(path)],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"nvcc failed on {stage} {' '.join(options)}:\n{result.stderr}")
    kernels = {}
    # ptxas reports each entry function in a block of its own: its frame, then its registers
    blocks = _ENTRY.split(result.stderr)[1:]
    for kernel, block in zip(blocks[::2], blocks[1::2], strict=True):
        stack, stores, loads = _FRAME.search(block).groups()
        kernels[kernel] = {"stack": int(stack), "spill_stores": int(stores),
                           "spill_loads": int(loads),
                           "registers": int(_REGISTERS.search(block).group(1))}
    return kernels


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arch", default="sm_90", help="nvcc -arch (sm_90: H100, H200)")
    parser.add_argument("--out", help="JSON file of every build's kernels")
    args = parser.parse_args(argv)
    if shutil.which("nvcc") is None:
        print("nvcc is not on PATH: nothing to compile", file=sys.stderr)
        return 2
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name, dim, settings, precision, stage, options in configurations():
            kernels = compile_stage(stage, options, args.arch, Path(folder))
            rows.append({"case": name, "dim": dim, "settings": settings,
                         "precision": precision, "stage": stage, "options": list(options),
                         "kernels": kernels})
            if stage in ("force", "density"):
                main_kernel = "compute_force" if stage == "force" else "compute_density_rate"
                k = kernels[main_kernel]
                switches = " ".join(o for o in options if o.startswith("-D") and
                                    not o.startswith("-DREAL"))
                print(f"{name} {dim}D {precision} {main_kernel}: {k['registers']} registers, "
                      f"{k['stack']} B stack, {k['spill_stores']} B spilled ({switches})")
    spilled = [r for r in rows if any(k["spill_stores"] for k in r["kernels"].values())]
    print(f"{len(rows)} builds compiled with nvcc -arch={args.arch}; {len(spilled)} spill")
    if args.out:
        nvcc = subprocess.run(["nvcc", "--version"], capture_output=True, text=True).stdout
        record = run_record("compile_check", with_card=False)
        record.update({"arch": args.arch, "nvcc": nvcc.strip().splitlines()[-1],
                       "builds": rows})
        write_record(record, args.out, "compile_check")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
