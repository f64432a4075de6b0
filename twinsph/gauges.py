"""Gauges: what users read off a run, computed where the backend holds the state.

- `pressure_at`: SPH-interpolated pressure at given points, kernel-weighted over fluid
  neighbours with the Shepard normalisation p(x) = sum_b p_b V_b W(x - x_b) / sum_b V_b W;
- `column_height_at`: the water-column height at a horizontal position: the top of the
  fluid above it (highest fluid particle less than dx from it, plus dx/2, among particles
  with fluid below); in 3D at an (x, z) point, or across the whole width at an x;
- `kinetic_energy`: 1/2 sum m |v|^2 over fluid particles [J, per metre of depth in 2D];
- particles lost (left the domain with on_leave='drop').
Per-body position, velocity, angle, force and torque are in the body series (`Recorder`).

The functions are written once for NumPy and CuPy arrays alike (`array_module`): the CPU
backends hand them their host arrays, the GPU backend its device arrays as they lie
(`GaugeParticles`, any particle order, the working precision), so a sample of a GPU run is
computed on the card from the resident state (positions and pressures in float64 there) and
only the few numbers it reads come back to the host.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .particles import FLUID
from .scene import Parameters


class GaugeParticles(NamedTuple):
    """What the gauges read, as a backend holds it: host (NumPy) or device (CuPy) arrays, in
    any particle order. `m` is an array, or the fluid's one mass where every fluid particle
    has it (the GPU keeps no mass array then)."""

    x: Any
    v: Any
    p: Any
    rho: Any
    m: Any
    kind: Any


def array_module(a):
    """numpy, or cupy for a CuPy array (without importing CuPy where it is not used)."""
    if type(a).__module__.split(".")[0] == "cupy":
        import cupy

        return cupy
    return np


def to_host(values) -> np.ndarray:
    """A float64 NumPy array of a NumPy or CuPy array."""
    if array_module(values) is not np:
        values = values.get()
    return np.asarray(values, dtype=np.float64)


def kernel_values(params: Parameters, r):
    """W(r, h) [1/m^d] of the scene's kernel, vectorised over a NumPy or CuPy array
    (docs/theory.md section 1; the same functions as the backends' kernels, checked against
    the reference's in the tests)."""
    xp = array_module(r)
    h, q = params.h, xp.asarray(r) / params.h
    if params.kernel == "wendland":
        alpha_d = 7.0 / (4.0 * np.pi * h**2) if params.dim == 2 else 21.0 / (16.0 * np.pi * h**3)
        w = (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0)
    else:
        alpha_d = 10.0 / (7.0 * np.pi * h**2) if params.dim == 2 else 1.0 / (np.pi * h**3)
        w = xp.where(q < 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * (2.0 - q) ** 3)
    return xp.where(q < 2.0, alpha_d * w, 0.0)


def _fluid(particles):
    """(xp, positions, pressures, volumes m/rho) of the fluid particles, float64."""
    xp = array_module(particles.x)
    fluid = particles.kind == FLUID
    x = particles.x[fluid].astype(xp.float64)
    rho = particles.rho[fluid].astype(xp.float64)
    m = particles.m[fluid] if np.ndim(particles.m) else particles.m
    return xp, x, particles.p[fluid].astype(xp.float64), m / rho


def pressure_at(points, particles, params: Parameters) -> np.ndarray:
    """Shepard-normalised SPH pressure [Pa] at each of `points` (P, d); NaN where no fluid
    particle lies within the support 2h. `particles`: `Particles` or `GaugeParticles`."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    xp, x, p, volume = _fluid(particles)
    sums = []
    for point in points:
        r = xp.sqrt(xp.sum((x - xp.asarray(point)) ** 2, axis=1))
        w = xp.where(r < params.support, volume * kernel_values(params, r), 0.0)
        sums.append(xp.stack([xp.sum(p * w), xp.sum(w)]))
    if not sums:
        return np.zeros(0)
    weighted, total = to_host(xp.stack(sums)).T
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, weighted / np.where(total > 0, total, 1.0), np.nan)


def column_height_at(positions, particles, params: Parameters) -> np.ndarray:
    """Height [m] of the water column at each horizontal position: the highest fluid particle
    less than dx from it (the lattice columns on either side) that has a fluid particle
    within 2h below it (lone spray does not count), plus dx/2; NaN where there is none. A
    position is an x (in 3D: across the whole width) or, in 3D, an (x, z) pair (the columns
    less than dx from it along both axes, as a wave gauge reads at a point).
    `particles`: `Particles` or `GaugeParticles`."""
    xp = array_module(particles.x)
    x = particles.x[particles.kind == FLUID].astype(xp.float64)
    out = np.full(len(positions), np.nan)
    for i, position in enumerate(positions):
        at = check_height_position(position, params.dim, f"height_at[{i}]")
        near = xp.abs(x[:, 0] - at[0]) < params.dx
        if len(at) == 2:
            near &= xp.abs(x[:, 2] - at[1]) < params.dx
        heights = xp.sort(x[:, 1][near])
        if len(heights) == 0:
            continue
        supported = xp.concatenate([xp.ones(1, bool), xp.diff(heights) < params.support])
        out[i] = float(heights[supported].max()) + 0.5 * params.dx
    return out


def check_height_position(position, dim: int, name: str = "height_at") -> tuple[float, ...]:
    """(x,) or, in 3D, (x, z) from a column-height position; ValueError naming it else."""
    values = np.atleast_1d(np.asarray(position, dtype=np.float64)).ravel()
    if len(values) == 1 or (len(values) == 2 and dim == 3):
        if np.all(np.isfinite(values)):
            return tuple(float(v) for v in values)
    where = "an x [m]" + (", or an (x, z) pair [m]" if dim == 3 else " (2D)")
    raise ValueError(f"{name}={position!r} is not valid: expected {where}, finite")


def kinetic_energy(particles) -> float:
    """1/2 sum m |v|^2 over fluid particles [J] (per metre of depth in 2D).
    `particles`: `Particles` or `GaugeParticles`."""
    xp = array_module(particles.v)
    fluid = particles.kind == FLUID
    v = particles.v[fluid].astype(xp.float64)
    m = particles.m[fluid] if np.ndim(particles.m) else particles.m
    return float(0.5 * xp.sum(m * xp.sum(v**2, axis=1)))


@dataclass
class Gauges:
    """Which gauges a run samples: pressure probes (points, SI) and column heights (an x,
    or in 3D an (x, z) point).

    Column names are one field each in a CSV header, with no comma or quote inside, so
    that `csv`, `numpy.genfromtxt(names=True)` and `pandas.read_csv` read one header field
    per column: `p_K [Pa]` is probe K of `pressure_points`, `height_K [m]` the column height
    at `height_at[K]`; `positions()` (written to run.json as `gauges`) says where each is.
    """

    pressure_points: list = field(default_factory=list)
    height_at: list = field(default_factory=list)
    #: sampled from the backend's own arrays (`GaugeParticles`: on the card for a GPU run);
    #: a subclass that reads more than those sets it False and gets host `Particles`
    on_device = True

    def check(self, dim: int) -> None:
        """ValueError naming the entry, before a run starts, for a probe that is not a
        finite point of the scene's dimension or a height position that is not an x (or in
        3D an (x, z) pair)."""
        for k, point in enumerate(self.pressure_points):
            values = np.asarray(point, dtype=np.float64)
            if values.shape != (dim,) or not np.all(np.isfinite(values)):
                raise ValueError(f"pressure_points[{k}]={point!r} is not valid: expected a "
                                 f"finite point of {dim} coordinates [m]")
        for k, position in enumerate(self.height_at):
            check_height_position(position, dim, f"height_at[{k}]")

    def columns(self) -> list[str]:
        names = ["t [s]", "kinetic energy [J]", "particles lost"]
        names += [f"p_{k} [Pa]" for k in range(len(self.pressure_points))]
        names += [f"height_{k} [m]" for k in range(len(self.height_at))]
        return names

    def positions(self) -> dict[str, dict]:
        """{column: where it samples}: {'point': [x, y(, z)]} for a pressure probe [m],
        {'x': x} or {'x': x, 'z': z} for a column height [m]."""
        out = {f"p_{k} [Pa]": {"point": [float(c) for c in point]}
               for k, point in enumerate(self.pressure_points)}
        for k, position in enumerate(self.height_at):
            values = np.atleast_1d(np.asarray(position, dtype=np.float64)).ravel()
            names = ("x", "z")[:len(values)]
            out[f"height_{k} [m]"] = dict(zip(names, map(float, values), strict=True))
        return out

    def sample(self, t: float, particles, params: Parameters, lost: int) -> list:
        """One row of `columns()`; `particles`: `Particles` or `GaugeParticles`."""
        row = [t, kinetic_energy(particles), lost]
        if self.pressure_points:
            row += list(pressure_at(self.pressure_points, particles, params))
        if self.height_at:
            row += list(column_height_at(self.height_at, particles, params))
        return row
