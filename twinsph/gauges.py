"""Gauges: what users read off a run, sampled on the host from the state.

- `pressure_at`: SPH-interpolated pressure at given points, kernel-weighted over fluid
  neighbours with the Shepard normalisation p(x) = sum_b p_b V_b W(x - x_b) / sum_b V_b W;
- `column_height_at`: the water-column height at given x: the top of the fluid above x
  (highest fluid particle less than dx from x, plus dx/2, among particles with fluid below);
- `kinetic_energy`: 1/2 sum m |v|^2 over fluid particles [J, per metre of depth in 2D];
- particles lost (left the domain with on_leave='drop').
Per-body position, velocity, angle, force and torque are in the body series (`Recorder`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .particles import FLUID, Particles
from .scene import Parameters


def kernel_values(params: Parameters, r: np.ndarray) -> np.ndarray:
    """W(r, h) [1/m^d] of the scene's kernel, vectorised (docs/theory.md section 1; the same
    functions as the backends' kernels, checked against the reference's in the tests)."""
    h, q = params.h, np.asarray(r) / params.h
    if params.kernel == "wendland":
        alpha_d = 7.0 / (4.0 * np.pi * h**2) if params.dim == 2 else 21.0 / (16.0 * np.pi * h**3)
        w = (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0)
    else:
        alpha_d = 10.0 / (7.0 * np.pi * h**2) if params.dim == 2 else 1.0 / (np.pi * h**3)
        w = np.where(q < 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * (2.0 - q) ** 3)
    return np.where(q < 2.0, alpha_d * w, 0.0)


def pressure_at(points, particles: Particles, params: Parameters) -> np.ndarray:
    """Shepard-normalised SPH pressure [Pa] at each of `points` (P, d); NaN where no fluid
    particle lies within the support 2h."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    fluid = particles.kind == FLUID
    x, p = particles.x[fluid], particles.p[fluid]
    volume = particles.m[fluid] / particles.rho[fluid]
    out = np.full(len(points), np.nan)
    for i, point in enumerate(points):
        r = np.linalg.norm(x - point, axis=1)
        near = r < params.support
        if not near.any():
            continue
        w = volume[near] * kernel_values(params, r[near])
        if w.sum() > 0:
            out[i] = float(np.sum(p[near] * w) / np.sum(w))
    return out


def column_height_at(xs, particles: Particles, params: Parameters) -> np.ndarray:
    """Height [m] of the water column at each horizontal position in `xs` (first axis): the
    highest fluid particle less than dx from x (the lattice columns on either side) that has
    a fluid particle within 2h below it (lone spray does not count), plus dx/2; NaN where
    there is none."""
    fluid = particles.kind == FLUID
    x = particles.x[fluid]
    out = np.full(len(np.atleast_1d(xs)), np.nan)
    for i, x0 in enumerate(np.atleast_1d(xs)):
        column = x[np.abs(x[:, 0] - x0) < params.dx]
        if len(column) == 0:
            continue
        heights = np.sort(column[:, 1])
        supported = np.r_[False, np.diff(heights) < params.support]
        supported[0] = True  # the lowest particle rests on the floor or on fluid below
        top = heights[supported].max() if supported.any() else np.nan
        out[i] = top + 0.5 * params.dx
    return out


def kinetic_energy(particles: Particles) -> float:
    """1/2 sum m |v|^2 over fluid particles [J] (per metre of depth in 2D)."""
    fluid = particles.kind == FLUID
    return float(0.5 * np.sum(particles.m[fluid] * np.sum(particles.v[fluid] ** 2, axis=1)))


@dataclass
class Gauges:
    """Which gauges a run samples: pressure probes (points, SI) and column heights (x).

    Column names are one field each in a CSV header, with no comma or quote inside, so
    that `csv`, `numpy.genfromtxt(names=True)` and `pandas.read_csv` read one header field
    per column: `p_K [Pa]` is probe K of `pressure_points`, `height_K [m]` the column height
    at `height_at[K]`; `positions()` (written to run.json as `gauges`) says where each is.
    """

    pressure_points: list = field(default_factory=list)
    height_at: list = field(default_factory=list)

    def columns(self) -> list[str]:
        names = ["t [s]", "kinetic energy [J]", "particles lost"]
        names += [f"p_{k} [Pa]" for k in range(len(self.pressure_points))]
        names += [f"height_{k} [m]" for k in range(len(self.height_at))]
        return names

    def positions(self) -> dict[str, dict]:
        """{column: where it samples}: {'point': [x, y(, z)]} for a pressure probe [m],
        {'x': x} for a column height [m]."""
        out = {f"p_{k} [Pa]": {"point": [float(c) for c in point]}
               for k, point in enumerate(self.pressure_points)}
        out |= {f"height_{k} [m]": {"x": float(x)} for k, x in enumerate(self.height_at)}
        return out

    def sample(self, t: float, particles: Particles, params: Parameters, lost: int) -> list:
        row = [t, kinetic_energy(particles), lost]
        if self.pressure_points:
            row += list(pressure_at(self.pressure_points, particles, params))
        if self.height_at:
            row += list(column_height_at(self.height_at, particles, params))
        return row
