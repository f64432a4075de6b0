"""The constants the kernels read, packed once per run (the mirror of reference/physics.py).

`pack_physics` fills the `Physics` struct of sph.cuh (all fields in the state's precision)
and `pack_grid` its `Grid` (float64 and int32, as the reference hashes in float64). Both are
computed on the host with the same Python expressions the reference uses, so the float64
numbers are the same to the last bit. Field order here must match sph.cuh.
"""

from __future__ import annotations

import numpy as np

from ..kernels import kernel_norm, kernel_w
from ..parameters import contact_law
from ..scene import Parameters

PHYSICS_SCALARS = (
    "h", "alpha_d", "inv_h", "grad_norm", "support2", "rho0", "c0", "gamma", "B",
    "p_background", "alpha", "nu", "diffusion", "eta2", "beta_wall", "density_band",
    "shift_coefficient", "w_dx",
    "mass_fluid", "mass_wall", "mass_body",
    "contact_distance", "contact_stiffness", "contact_damping",
)

GRID_DTYPE = np.dtype([
    ("lo", np.float64, 3), ("cell_size", np.float64, 3), ("box_length", np.float64, 3),
    ("shape", np.int32, 3), ("n_cells", np.int32), ("dim", np.int32),
    ("pad_", np.int32, 3),
])


def physics_dtype(real) -> np.dtype:
    """The numpy layout of `struct Physics` for REAL = `real` (float32 or float64)."""
    fields = [(name, real) for name in PHYSICS_SCALARS]
    fields += [("gravity", real, 3), ("box_length", real, 3)]
    return np.dtype(fields)


def pack_physics(params: Parameters, box_length: np.ndarray, real,
                 kind_masses: tuple[float, float, float] | None = None) -> np.ndarray:
    """`struct Physics` as a (1,) structured array in precision `real`; kind_masses: the
    one particle mass of the fluid, the walls and the bodies (gpu/layout.py `kind_masses`;
    None, zeros: the kernels read each particle's own)."""
    h = params.h
    alpha_d = kernel_norm(params.kernel, params.dim, h)
    u_ref = getattr(params, "u_ref", 0.0)
    values = {
        "h": h,
        "alpha_d": alpha_d,
        "inv_h": 1.0 / h,
        "grad_norm": alpha_d / (h * h),
        "support2": params.support * params.support,
        "rho0": params.rho0,
        "c0": params.c0,
        "gamma": params.gamma,
        "B": params.B,
        "p_background": params.p_background,
        "alpha": params.alpha,
        "nu": params.nu,
        "diffusion": params.delta * params.h * params.c0,
        "eta2": 0.01 * params.h**2,
        "beta_wall": 0.02 * params.c0**2,
        "density_band": params.density_band,
        "shift_coefficient": params.cfl * (u_ref / params.c0) * (2.0 * params.h) ** 2,
        "w_dx": kernel_w(params.kernel, params.dx / params.h, alpha_d),
        **dict(zip(("contact_distance", "contact_stiffness", "contact_damping"),
                   contact_law(params), strict=True)),
    }
    masses = kind_masses if kind_masses is not None else (0.0, 0.0, 0.0)
    values.update(zip(("mass_fluid", "mass_wall", "mass_body"), masses, strict=True))
    out = np.zeros(1, physics_dtype(real))
    for name, value in values.items():
        out[name] = value
    gravity = np.zeros(3)
    gravity[: params.dim] = params.gravity
    out["gravity"] = gravity
    lengths = np.zeros(3)
    lengths[: params.dim] = box_length
    out["box_length"] = lengths
    return out


def pack_grid(grid) -> np.ndarray:
    """`struct Grid` from a twinsph.grid.Grid (lo, cell_size, shape, box_length)."""
    dim = len(grid.lo)
    out = np.zeros(1, GRID_DTYPE)
    for name, value in (("lo", grid.lo), ("cell_size", grid.cell_size),
                        ("box_length", grid.box_length)):
        row = np.zeros(3)
        row[:dim] = value
        out[name] = row
    shape = np.ones(3, np.int32)
    shape[:dim] = grid.shape
    out["shape"] = shape
    out["n_cells"] = int(np.prod(grid.shape))
    out["dim"] = dim
    return out


def as_device_bytes(packed: np.ndarray):
    """The packed struct as a device byte buffer, passed to kernels as `const T*`."""
    import cupy

    return cupy.asarray(packed.view(np.uint8))
