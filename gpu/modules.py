"""Compiling the stage kernels: one cupy.RawModule per stage and scene configuration.

Each stage's .cu file is compiled with -D defines for only what the scene uses (a scene with
no body carries no body code), cached per (stage, options) with functools.lru_cache, and
compiled before the time loop (the backend asks for every kernel when it is built).

Options: `-std=c++17`; in float64 also `--fmad=false`, so that a*b + c is rounded twice as
in the Numba reference (which never contracts to fused multiply-adds) and float64 results
agree with it to ~1e-15; float32 keeps the default fused multiply-adds. Fast math is not
used in either precision: it would replace division and sqrt by approximations and flush
denormals, for little gain in these memory- and latency-bound kernels.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

GPU_DIR = Path(__file__).resolve().parent
_INCLUDE = re.compile(r'^\s*#include\s+"([\w.]+)"\s*$', re.M)
_PRAGMA_ONCE = re.compile(r"^\s*#pragma\s+once\s*$", re.M)

#: The kernels of each stage's module.
KERNELS = {
    "table": ("calc_hash", "reorder_data", "find_cell_range", "watch", "largest_displacement",
              "count_pairs", "list_pairs"),
    "density": ("compute_density_rate", "update_density_pressure", "wall_pressure"),
    "force": ("compute_force",),
    "advect": ("advect", "fluid_time_step", "time_step"),
    "body": ("body_force_torque", "move_body", "place_body_particles"),
}

#: The switches each stage's source reads (everything else would only multiply the cache).
STAGE_DEFINES = {
    "table": ("DIM", "PERIODIC_MASK", "REACH"),
    "density": ("DIM", "PERIODIC_MASK", "REACH", "KERNEL_WENDLAND", "SUMMATION", "USE_DELTA",
                "DELTA_HYDROSTATIC", "USE_SHIFTING", "USE_DBC", "PRESSURE_WALLS", "ADAMI",
                "PRESSURE_BODIES", "NO_SLIP", "UNIFORM_MASS"),
    "force": ("DIM", "PERIODIC_MASK", "REACH", "KERNEL_WENDLAND", "USE_WALLS", "USE_BODIES",
              "USE_ARTIFICIAL_VISCOSITY", "USE_LAMINAR_VISCOSITY", "USE_GRAVITY", "ONE_PASS",
              "USE_DELTA", "DELTA_HYDROSTATIC", "DELTA_LAGGED", "USE_DBC", "PRESSURE_WALLS",
              "PRESSURE_BODIES", "NO_SLIP", "UNIFORM_MASS", "FRAME_BY_ID"),
    "advect": ("DIM", "DAMPING", "USE_SHIFTING", "SUMMATION", "PREDICTOR_CORRECTOR",
               "ONE_PASS", "USE_BODIES", "USE_LAMINAR_VISCOSITY", "USE_DBC"),
    "body": ("DIM", "USE_FRAMES"),
}


def source(stage: str) -> str:
    """The stage's CUDA source with its local headers pasted in, each once, so that CuPy's
    compile cache keys on the whole text."""
    seen: set[str] = set()

    def expand(text: str) -> str:
        def paste(match: re.Match) -> str:
            header = match.group(1)
            if header in seen:
                return ""
            seen.add(header)
            return expand(_PRAGMA_ONCE.sub("", (GPU_DIR / header).read_text()))

        return _INCLUDE.sub(paste, text)

    return expand((GPU_DIR / f"{stage}.cu").read_text())


@dataclass(frozen=True)
class SceneConfig:
    """What a scene compiles in: the stage plan and parameters as compile-time switches."""

    precision: str  # 'float32' or 'float64'
    defines: tuple[tuple[str, int], ...]

    def options(self, stage: str) -> tuple[str, ...]:
        wanted = STAGE_DEFINES[stage]
        real = "double" if self.precision == "float64" else "float"
        opts = ["-std=c++17", f"-DREAL={real}"]
        if self.precision == "float64":
            opts.append("--fmad=false")
        opts += [f"-D{name}={value}" for name, value in self.defines if name in wanted]
        return tuple(opts)


def scene_config(params, plan, precision: str, uniform_mass: bool = False,
                 frames_by_id: bool = False) -> SceneConfig:
    """The switches of a scene: dimension, kernel, density method and terms, wall model,
    periodic axes, integrator, settling damping, whether each kind of particle has one
    mass (gpu/layout.py `kind_masses`) and whether the frame-table rows follow from the
    scene indices (`first_boundary_id`)."""
    periodic_mask = 0
    for axis in params.periodic:
        periodic_mask |= 1 << axis
    continuity = params.density_method == "continuity"
    defines = {
        "DIM": params.dim,
        "PERIODIC_MASK": periodic_mask,
        # the stencil's reach in cells, params.cells_per_support (sph.cuh NEIGHBOUR_CELLS)
        "REACH": params.cells_per_support,
        "KERNEL_WENDLAND": int(params.kernel == "wendland"),
        "SUMMATION": int(not continuity),
        "USE_DELTA": int(continuity and params.delta > 0),
        "DELTA_HYDROSTATIC": int(continuity and params.delta > 0
                                 and params.delta_method == "fourtakas"),
        "USE_SHIFTING": int(bool(getattr(params, "shifting", False))),
        # boundary 'dbc' or 'adami': the walls are particles with a density and a pressure,
        # not the Monaghan (2005) force (no USE_WALLS, no frame table); 'dbc' carries their
        # density by continuity, 'adami' extrapolates their pressure from the fluid's, and
        # with 'adami' bodies too carry pressure (PRESSURE_BODIES)
        "USE_WALLS": int(plan.has_walls and not plan.pressure_walls),
        "USE_DBC": int(plan.dbc),
        "ADAMI": int(plan.adami),
        "PRESSURE_WALLS": int(plan.pressure_walls),
        "PRESSURE_BODIES": int(plan.pressure_bodies),
        # wall_slip 'no-slip': wall_pressure also writes v_visc, the viscous terms read it
        "NO_SLIP": int(plan.no_slip),
        "USE_FRAMES": int(plan.has_frames),
        "USE_BODIES": int(plan.has_bodies),
        "USE_ARTIFICIAL_VISCOSITY": int(params.alpha > 0),
        "USE_LAMINAR_VISCOSITY": int(params.nu > 0),
        "USE_GRAVITY": int(any(g != 0.0 for g in params.gravity)),
        "DAMPING": int(params.damping_time > 0),
        "PREDICTOR_CORRECTOR": int(params.integrator == "predictor-corrector"),
        "ONE_PASS": int(plan.one_pass),
        "DELTA_LAGGED": int(plan.one_pass and continuity and params.delta > 0
                            and params.delta_lagged),
        "UNIFORM_MASS": int(uniform_mass),
        "FRAME_BY_ID": int(frames_by_id),
    }
    return SceneConfig(precision, tuple(sorted(defines.items())))


@functools.lru_cache(maxsize=None)  # noqa: UP033 (an explicit, unbounded cache)
def load_module(stage: str, options: tuple[str, ...]):
    """The compiled module of `stage` under `options` (compiled once per process)."""
    import cupy

    module = cupy.RawModule(code=source(stage), options=options)
    for name in KERNELS[stage]:
        module.get_function(name)  # compiles now, never inside the time loop
    return module


class StageKernels:
    """The kernels of one stage, as attributes, compiled for one scene configuration."""

    def __init__(self, stage: str, config: SceneConfig) -> None:
        module = load_module(stage, config.options(stage))
        for name in KERNELS[stage]:
            setattr(self, name, module.get_function(name))
