"""compute_force on the device (kernel in force.cu; reference/force.py).

Pressure gradient with artificial viscosity (Monaghan 1992), laminar viscosity (Morris et
al. 1997), the Monaghan (2005) boundary law for walls and bodies, the body reactions and
contacts, gravity: each only where the scene's compile-time switches put it.
"""

from __future__ import annotations

import numpy as np

from .table import blocks_for

#: The force kernel holds ~120-150 registers per thread; 128 threads a block keep several
#: blocks resident per multiprocessor.
FORCE_THREADS = 128


def compute_force(kernels, state, grid_buffer, phys_buffer) -> None:
    """acc, contact_acc and visc_max of every particle (sorted order); compiled with
    ONE_PASS (integrator 'verlet-dualsphysics'), also drho and n_fluid_neighbours (with
    DELTA_LAGGED, the diffusion from rho_start, rho^{n-1}); with NO_SLIP the viscous terms
    of pairs with walls and bodies read their v_visc."""
    n = state.n
    kernels.compute_force((blocks_for(n, FORCE_THREADS),), (FORCE_THREADS,), (
        state.x, state.v, state.rho, state.p, state.optional("m"), state.kind,
        state.optional("body_id", np.int32), state.optional("frame_id", np.int32),
        state.original_id, np.int32(state.first_boundary),
        state.optional("normal"), state.optional("tangent1"), state.optional("tangent2"),
        state.optional("spacing"), state.optional("curved", np.int8),
        state.cell_start, state.cell_end, phys_buffer, grid_buffer, state.acc,
        state.optional("contact_acc"), state.visc_max, state.drho,
        state.n_fluid_neighbours, state.optional("rho_start"), state.optional("v_visc"),
        np.int32(n)))

