"""compute_density_pressure on the device (kernels in density.cu; reference/density.py).

Continuity (drho_a/dt = sum_b m_b v_ab . grad_a W_ab, with delta-SPH of Molteni &
Colagrossi 2009) or summation (rho_a = sum_b m_b W_ab, Monaghan 1992), then the Tait
pressure p = B [(rho/rho0)^gamma - 1] + p_background (Monaghan 1994); with boundary 'adami',
then the walls' and bodies' pressure extrapolated from the fluid's (Adami et al. 2012).
"""

from __future__ import annotations

import numpy as np

from .table import THREADS, blocks_for


def compute_density_pressure(kernels, state, grid_buffer, phys_buffer, density_step) -> None:
    """Density rate (or summed density) of every fluid particle, then rho and p.

    density_step: a () float64 device array [s], dt/2 after the drift or 0.
    """
    n = state.n
    blocks = (blocks_for(n),)
    kernels.compute_density_rate(blocks, (THREADS,), (
        state.x, state.v, state.rho, state.optional("m"), state.kind, state.cell_start,
        state.cell_end, phys_buffer, grid_buffer, state.drho, state.optional("rho_new"),
        state.n_fluid_neighbours, state.optional("shift"), np.int32(n)))
    update_pressure(kernels, state, grid_buffer, phys_buffer, density_step)


def update_pressure(kernels, state, grid_buffer, phys_buffer, density_step) -> None:
    """rho from the summed density or rho += density_step drho (continuity), then p."""
    n = state.n
    kernels.update_density_pressure((blocks_for(n),), (THREADS,), (
        state.x, state.rho, state.p, state.drho, state.optional("rho_new"), state.kind,
        phys_buffer, grid_buffer, density_step, np.int32(n)))


def wall_pressure(kernels, state, grid_buffer, phys_buffer, body_acc) -> None:
    """The walls' and bodies' pressure and density extrapolated from the fluid's (boundary
    'adami'; Adami et al. 2012), after the fluid's are updated; compiled with NO_SLIP, also
    their no-slip velocity v_visc (eqs. 22-23). body_acc: (nb, DIM) float64 device array,
    each body's acceleration (a placeholder without bodies)."""
    n = state.n
    kernels.wall_pressure((blocks_for(n),), (THREADS,), (
        state.x, state.v, state.rho, state.p, state.kind, state.optional("body_id", np.int32),
        body_acc, state.cell_start, state.cell_end, phys_buffer, grid_buffer,
        state.optional("v_visc"), np.int32(n)))
