"""Time series sampled during a run: per-body trajectories and the surge front."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

#: The most samples of the time series a run keeps (they are held in memory), snapshots it
#: writes and checkpoints it takes; an interval that asks for more is refused by name.
MAX_SAMPLES = 1_000_000
MAX_SNAPSHOTS = 10_000
MAX_CHECKPOINTS = 10_000


def check_interval(name: str, interval: Any, t_end: float | None = None,
                   max_count: int | None = None) -> float | None:
    """`interval` [s of simulated time] checked: None (the caller's default) or a number > 0
    (inf: never); with `t_end` and `max_count`, at most `max_count` intervals in t_end.
    ValueError names the field, the value and what is valid."""
    if interval is None:
        return None
    if isinstance(interval, bool | np.bool_) or not isinstance(interval, numbers.Real):
        raise ValueError(f"{name}={interval!r} is not valid: expected a number > 0 [s]")
    value = float(interval)
    if not value > 0:  # also NaN
        raise ValueError(f"{name}={interval!r} is not valid: expected a number > 0 [s]")
    if t_end is not None and max_count is not None and math.isfinite(value):
        count = t_end / value
        if count > max_count:
            raise ValueError(
                f"{name}={interval!r} is not valid: it asks for {count:.3g} in t_end = "
                f"{t_end:g} s, more than {max_count}; expected {name} >= t_end/{max_count} = "
                f"{t_end / max_count:.3g} s"
            )
    return value


class Recorder:
    """Samples the run every `sample_interval` seconds of simulated time.

    Body series (arrays with a leading time axis of S samples, nb bodies): t (S,),
    center, velocity (S, nb, d), angle (S, nb) (2D), quaternion (S, nb, 4) (3D),
    omega (S, nb, 3) body frame, force, contact_force (S, nb, d) and torque,
    contact_torque (S, nb, 3); the hydrodynamic force and torque are those of the fluid.
    Front series: t (S,), x (S,) [m].
    """

    def __init__(self, sim, sample_interval: float = np.inf) -> None:
        self.sim = sim
        self.sample_interval = check_interval("sample_interval", sample_interval)
        self.next_time = 0.0
        self.times: list[float] = []
        self.fronts: list[float] = []
        self.body_rows: list[dict[str, np.ndarray]] = []
        self.writer = None  # a twinsph.output.RunWriter: snapshots, checkpoints
        self.gauges = None  # a twinsph.gauges.Gauges, sampled with the rest
        self.gauge_rows: list[list[float]] = []
        self.has_front = sim.particle_counts["fluid"] > 0 and any(
            g != 0.0 for g in sim.params.gravity
        )

    def next_event_time(self) -> float:
        """When the recorder (or its writer) next wants to look at the run [s]."""
        if self.writer is None:
            return self.next_time
        return min(self.next_time, self.writer.next_output, self.writer.next_checkpoint)

    def sample(self, sim, force: bool = False) -> None:
        if not force and sim.t < self.next_time:
            if self.writer is not None:
                self.writer.maybe_snapshot(sim)
            return
        if self.times and self.times[-1] == sim.t:
            return
        self.times.append(sim.t)
        self._advance_next_time(sim.t)
        if self.has_front:
            self.fronts.append(sim.backend.front_position())
        if self.gauges is not None:
            # the backend's own arrays (on the card for a GPU run), or a host copy for
            # gauges that read more than GaugeParticles holds
            particles = (sim.backend.gauge_particles() if self.gauges.on_device
                         else sim.backend.state()[0])
            self.gauge_rows.append(self.gauges.sample(sim.t, particles, sim.params,
                                                      sim.backend.lost))
        if sim.plan.has_bodies:
            bd = sim.backend.bodies_state()
            self.body_rows.append({
                "center": bd.center, "velocity": bd.velocity, "angle": bd.angle,
                "quaternion": bd.quaternion, "omega": bd.omega, "force": bd.force,
                "torque": bd.torque, "contact_force": bd.contact_force,
                "contact_torque": bd.contact_torque,
            })
        if self.writer is not None:
            self.writer.maybe_snapshot(sim)

    def _advance_next_time(self, t: float) -> None:
        """The first sample time after t: next_time + k sample_interval, by repeated
        addition while few intervals are passed, else in one jump (an interval far below
        the step, or below t's rounding, would otherwise loop for ever)."""
        interval = self.sample_interval
        behind = (t - self.next_time) / interval
        if behind > 64:
            self.next_time += math.floor(behind) * interval
        for _ in range(128):
            if self.next_time > t:
                return
            self.next_time += interval
        self.next_time = float(np.nextafter(t, np.inf))  # interval below t's rounding

    def body_series(self) -> dict[str, np.ndarray]:
        if not self.body_rows:
            return {}
        out = {"t": np.asarray(self.times)}
        for key in self.body_rows[0]:
            out[key] = np.stack([row[key] for row in self.body_rows])
        return out

    def gauge_series(self) -> dict[str, np.ndarray]:
        """{column name: (S,) values} of the gauges, if any were asked for."""
        if self.gauges is None or not self.gauge_rows:
            return {}
        table = np.asarray(self.gauge_rows, dtype=np.float64)
        return {name: table[:, i] for i, name in enumerate(self.gauges.columns())}

    def front_series(self) -> dict[str, np.ndarray]:
        if not self.has_front:
            return {}
        return {"t": np.asarray(self.times), "x": np.asarray(self.fronts)}
