"""Run one validation case at one resolution and keep what the tables and plots need.

A run that stops on a fault (`twinsph.SimulationFault`: NaN, density out of band, a
particle moving too far or leaving the domain) is returned as a record with `fault` set and
no metrics, never raised: the validation, sweep and stress commands report it as a row.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

import twinsph
from benchmarks.cost import estimate_run
from benchmarks.validation_cases import Series, ValidationCase
from twinsph.particles import FLUID


@dataclass
class RunRecord:
    """One run: its setting, its cost and what it gave (series in the data's variables)."""

    case: str
    resolution: int
    dx: float
    backend: str
    precision: str
    overrides: dict
    particles: int = 0
    steps: int = 0
    t: float = 0.0
    t_end: float = 0.0
    wall_time: float = math.nan  # [s] of the time loop (set-up and compilation excluded)
    setup_time: float = math.nan  # [s] building the scene and the backend, first evaluation
    device: str = ""
    fault: str | None = None
    series: dict = field(default_factory=dict)  # name -> Series
    metrics: dict = field(default_factory=dict)
    estimate_s: float = math.nan
    largest_fluid_speed: float = math.nan  # [m/s] max |v| over the fluid where the run ended

    def to_json(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "series"}
        out["series"] = {k: s.to_json() for k, s in self.series.items()}
        return out

    @classmethod
    def from_json(cls, d: dict) -> RunRecord:
        d = dict(d)
        series = {k: Series.from_json(s) for k, s in d.pop("series", {}).items()}
        return cls(**d, series=series)


def default_precision(backend: str) -> str:
    return "float32" if backend == "gpu" else "float64"


def run_validation(vcase: ValidationCase, resolution: int, backend: str = "reference",
                   precision: str | None = None, overrides: dict | None = None,
                   t_end: float | None = None, progress: bool = False) -> RunRecord:
    """Run `vcase` at `resolution` (spacings across its length scale) and score it."""
    precision = precision or default_precision(backend)
    overrides = dict(overrides or {})
    t_end = vcase.t_end if t_end is None else t_end
    record = RunRecord(case=vcase.name, resolution=resolution, dx=vcase.dx(resolution),
                       backend=backend, precision=precision, overrides=overrides, t_end=t_end)
    start = time.perf_counter()
    scene = vcase.scene(resolution, overrides)
    params = scene.resolve()
    record.estimate_s = estimate_run(scene, t_end, backend, precision).seconds
    gauges = vcase.gauges(params)
    try:
        sim = twinsph.Simulation(scene, backend=backend, precision=precision)
    except twinsph.SimulationFault as fault:
        record.fault = str(fault)
        return record
    record.setup_time = time.perf_counter() - start
    record.particles = sim.particle_counts["total"]
    record.device = getattr(sim.backend, "device", "")
    from twinsph.recorder import Recorder

    recorder = Recorder(sim, sample_interval=t_end / vcase.sample_count)
    recorder.gauges = gauges
    wall_start = time.perf_counter()
    try:
        sim.run(t_end, recorder=recorder, progress=progress)
    except twinsph.SimulationFault as fault:
        record.fault = str(fault)
    record.wall_time = time.perf_counter() - wall_start
    record.steps, record.t = sim.steps, sim.t
    particles, _ = sim.backend.state()
    fluid = particles.kind == FLUID
    if fluid.any():
        record.largest_fluid_speed = float(np.linalg.norm(particles.v[fluid], axis=1).max())
    result = sim.result(recorder, record.wall_time, None)
    try:
        record.series = vcase.series(result, gauges)
    except (KeyError, IndexError, ValueError) as error:  # a run that stopped at once
        record.fault = record.fault or f"no series: {error}"
        return record
    if record.fault is None:
        record.metrics = vcase.metrics(record.series)
    return record
