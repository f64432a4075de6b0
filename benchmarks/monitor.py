"""What a stress run watches: largest density deviation, total energy, particles lost.

`StabilityMonitor` is a `twinsph.gauges.Gauges` (the recorder samples it like any gauge)
that also keeps its own rows, so a run that stops on a fault still has them.

Total energy (2D: per metre of depth) of fluid and body particles,
    E = sum_a m_a (|v_a|^2 / 2 - g . x_a + e(rho_a)),
with the Tait fluid's specific internal energy e(rho) = int_rho0^rho p / rho'^2 drho'
(docs/theory.md section 2; p = B [(rho/rho0)^gamma - 1] + p_background):
    e = B / ((gamma - 1) rho0) [(rho/rho0)^(gamma-1) - 1] + (B - p_b) (1/rho - 1/rho0)
(gamma = 1: B/rho0 ln(rho/rho0) + ...), plus the potential of the repulsive boundary force
(reference/boundary.py, docs/theory.md section 6.2), pair by pair,
    U_ak = m_a m_k / (m_a + m_k) chi(x) beta int_{y/h}^2 Phi(s)/s ds,
whose derivative along the normal is the force's magnitude (the tangential weight chi is
held fixed: it is the potential of the force as it acts, along n_k only). Without U a run
whose first fluid layer starts inside the walls' range shows the wall's push at the start
as an energy gain. Left out: a body's rotational energy beyond its particles' sum.
Artificial viscosity dissipates energy by design, so a dam break's E falls; a rise is the
warning sign.
The energy scale for the drift is the initial potential energy above the lowest fluid
particle or the initial kinetic energy, whichever is larger.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from twinsph.gauges import Gauges, kinetic_energy, pressure_at
from twinsph.grid import make_grid
from twinsph.particles import BODY, FLUID, LOST, WALL
from twinsph.reference.arrays import SurfaceFrames
from twinsph.reference.boundary import boundary_strength, monaghan_phi
from twinsph.reference.table import build_table, table_pairs


def internal_energy(rho: np.ndarray, params) -> np.ndarray:
    """Specific internal energy e(rho) [J/kg] of the Tait fluid, zero at rho0."""
    rho0, gamma, B, pb = params.rho0, params.gamma, params.B, params.p_background
    if gamma == 1.0:
        first = B / rho0 * np.log(rho / rho0)
    else:
        first = B / ((gamma - 1.0) * rho0) * ((rho / rho0) ** (gamma - 1.0) - 1.0)
    return first + (B - pb) * (1.0 / rho - 1.0 / rho0)


def total_energy(particles, params) -> float:
    """E [J] of the fluid and body particles (see the module docstring)."""
    g = np.asarray(params.gravity, float)
    moving = (particles.kind == FLUID) | (particles.kind == BODY)
    m, x, v = particles.m[moving], particles.x[moving], particles.v[moving]
    e = np.zeros(len(m))
    fluid = particles.kind[moving] == FLUID
    e[fluid] = internal_energy(particles.rho[moving][fluid], params)
    bulk = float(np.sum(m * (0.5 * np.sum(v * v, axis=1) - x @ g + e)))
    return bulk + boundary_potential(particles, params)


@njit(cache=True)
def phi_over_q_integral(q):
    """int_q^2 Phi(s)/s ds of Monaghan's Phi (reference/boundary.py), piece by piece:
    (2/3) ln s below 2/3, 2s - 3s^2/4 up to 1, 2 ln s - 2s + s^2/4 up to 2."""
    if q >= 2.0:
        return 0.0
    total = 0.0
    if q < 1.0:
        total += (2.0 * math.log(2.0) - 4.0 + 1.0) - (0.0 - 2.0 + 0.25)  # [1, 2]
        lower = max(q, 2.0 / 3.0)
        total += (2.0 - 0.75) - (2.0 * lower - 0.75 * lower * lower)  # [lower, 1]
        if q < 2.0 / 3.0:
            total += (2.0 / 3.0) * (math.log(2.0 / 3.0) - math.log(q))  # [q, 2/3]
        return total
    return (2.0 * math.log(2.0) - 4.0 + 1.0) - (2.0 * math.log(q) - 2.0 * q + 0.25 * q * q)


@njit(cache=True)
def _boundary_potential(pairs, x, m, kind, body_id, normal, tangent1, tangent2, spacing,
                        curved, h, beta):
    total = 0.0
    rak = np.empty(x.shape[1])
    frames = SurfaceFrames(normal, tangent1, tangent2, spacing, curved)
    for j in range(pairs.shape[0]):
        a, k = pairs[j, 0], pairs[j, 1]
        ka, kk = kind[a], kind[k]
        # each force of the law once: on fluid or body a from wall k, on fluid a from body
        # k, on body a from another body k (the reverse pair holds the other direction)
        if not ((kk == WALL and (ka == FLUID or ka == BODY))
                or (kk == BODY and (ka == FLUID or (ka == BODY and body_id[a] != body_id[k])))):
            continue
        y = 0.0
        for d in range(x.shape[1]):
            rak[d] = x[a, d] - x[k, d]
            y += rak[d] * normal[k, d]
        if y <= 0.0 or y >= 2.0 * h:
            continue
        strength = boundary_strength(rak, k, frames, h, beta)
        chi = strength / (beta / y * monaghan_phi(y / h))
        total += m[a] * m[k] / (m[a] + m[k]) * chi * beta * phi_over_q_integral(y / h)
    return total


def boundary_potential(particles, params) -> float:
    """The repulsive boundary force's potential U = sum U_ak [J] (module docstring), over
    the pairs within 2h found with the reference's table on a grid around the particles
    (not periodic: no case has walls across a periodic axis)."""
    boundary = (particles.kind == WALL) | (particles.kind == BODY)
    if not boundary.any():
        return 0.0
    active = particles.kind != LOST
    x = np.ascontiguousarray(particles.x[active])
    support = params.support
    grid = make_grid(x.min(axis=0) - support, x.max(axis=0) + support, support)
    n = len(x)
    head = np.full(int(np.prod(grid.shape)), -1, np.int64)
    next_in_cell = np.full(n, -1, np.int64)
    cell_of = np.full(n, -1, np.int64)
    kind = np.ascontiguousarray(particles.kind[active])
    build_table(x, kind, grid, head, next_in_cell, cell_of)
    pairs = table_pairs(x, grid, head, next_in_cell, cell_of)
    return float(_boundary_potential(
        pairs, x, particles.m[active], kind, particles.body_id[active],
        particles.normal[active], particles.tangent1[active], particles.tangent2[active],
        particles.spacing[active], particles.curved[active], params.h,
        0.02 * params.c0**2))


def energy_scale(particles, params) -> float:
    """max(initial potential energy above the lowest fluid particle, kinetic energy) [J]."""
    g = math.sqrt(sum(c * c for c in params.gravity))
    moving = (particles.kind == FLUID) | (particles.kind == BODY)
    fluid = particles.kind == FLUID
    y_low = particles.x[fluid, 1].min() if fluid.any() else 0.0
    potential = float(np.sum(particles.m[moving] * g * (particles.x[moving, 1] - y_low)))
    kinetic = float(0.5 * np.sum(particles.m[moving] * np.sum(particles.v[moving] ** 2, axis=1)))
    return max(potential, kinetic, 1e-30)


class StabilityMonitor(Gauges):
    """Gauges plus max |rho/rho0 - 1| over fluid and total energy; keeps its rows."""

    on_device = False  # its energies read the bodies and every field: the host copy

    def __init__(self, pressure_points=None) -> None:
        super().__init__(pressure_points=list(pressure_points or []))
        self.rows: list[list[float]] = []
        self.scale = math.nan

    def columns(self) -> list[str]:
        return super().columns() + ["max |rho/rho0 - 1|", "energy [J]"]

    def sample(self, t, particles, params, lost) -> list:
        fluid = particles.kind == FLUID
        deviation = float(np.max(np.abs(particles.rho[fluid] / params.rho0 - 1.0))) \
            if fluid.any() else 0.0
        if not self.rows:
            self.scale = energy_scale(particles, params)
        row = [t, kinetic_energy(particles), lost]
        if self.pressure_points:
            row += list(pressure_at(self.pressure_points, particles, params))
        row += [deviation, total_energy(particles, params)]
        self.rows.append(row)
        return row

    def summary(self) -> dict[str, float]:
        """t reached, largest density deviation, energy drift (end - start) and largest gain
        over the scale, particles lost, and the last probe readings [Pa]."""
        if not self.rows:
            return {"t": 0.0, "max_density_deviation": math.nan, "energy_drift": math.nan,
                    "energy_gain_max": math.nan, "lost": 0, "probes": []}
        table = np.asarray(self.rows, float)
        energy = table[:, -1]
        good = np.isfinite(energy)
        e0 = energy[0]
        drift = (energy[good][-1] - e0) / self.scale if good.any() else math.nan
        gain = float(np.max(energy[good] - e0) / self.scale) if good.any() else math.nan
        n_probes = len(self.pressure_points)
        return {"t": float(table[-1, 0]),
                "max_density_deviation": float(np.nanmax(table[:, -2])),
                "energy_drift": float(drift), "energy_gain_max": gain,
                "lost": int(table[-1, 2]),
                "probes": [float(v) for v in table[-1, 3:3 + n_probes]]}
