"""The backend interface: what the driver, the outputs and the checkpoints call, whole.

Every backend (twinsph.reference, twinsph.cpu, twinsph.gpu) implements all of it; the core
calls nothing else and probes for nothing. The stages are the poster's, in the order the
driver runs them (twinsph/plan.py says which a scene needs); the read-outs bring state to
the host in scene order, whatever order a backend stores its particles in.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .gauges import GaugeParticles
from .particles import Bodies, Particles


@runtime_checkable
class Backend(Protocol):
    name: str  # 'reference', 'parallel' or 'gpu'
    device: str  # what runs it, in words
    precision: str  # 'float32' or 'float64'
    read_interval: int  # steps between the driver's reads of the clock and the faults
    #: time steps computed when the faulty step ended, where a backend learns of a fault
    #: later than the step it happened in (the GPU); None where it knows at once
    fault_time_step_calls: int | None
    #: where the last fault was found, in words, for the fault's message ('' on one process;
    #: 'found on rank 1 of 2' under MPI, twinsph/ranks)
    fault_place: str

    @property
    def lost(self) -> int:
        """Fluid particles dropped on leaving the domain (on_leave='drop')."""

    # ------------------------------------------------------------------ the stages
    def build_table(self) -> None:
        """The cell table of the positions (or the one kept under a table skin)."""

    def compute_density_pressure(self, density_step: float = 0.0) -> None:
        """Density (continuity rate or summation), then the Tait pressure."""

    def compute_force(self) -> None:
        """Accelerations, body reactions and contacts, the largest viscous speeds."""

    def compute_rates(self) -> None:
        """The one-pass integrator's evaluation: pressure, then force and density rate."""

    def advect(self, phase: str, dt: Any, t: Any = 0.0) -> None:
        """One integrator phase of the fluid at simulated time t."""

    def move_body(self, phase: str, dt: Any) -> None:
        """Body forces and torques, one integrator phase of the bodies."""

    def find_surface(self) -> np.ndarray:
        """Free-surface flags (N,) int8 of the current state, scene order (pictures)."""

    # ------------------------------------------------------------------ the driver's view
    def clock(self, t: float) -> Any:
        """The simulated-time handle the driver advances (a float, or a device scalar)."""

    def time_step(self) -> Any:
        """The next dt [s], in the clock's kind."""

    def check(self) -> tuple[int, int]:
        """(fault code, original particle index) of the first fault, or (NO_FAULT, -1)."""

    def step_graph(self) -> Any:
        """A graph the driver may capture steps into (gpu/graph.py), or None."""

    def state(self) -> tuple[Particles, Bodies]:
        """Copies of the particles and bodies on the host, scene order."""

    def bodies_state(self) -> Bodies:
        """A copy of the bodies on the host."""

    def gauge_particles(self) -> GaugeParticles:
        """What the gauges read, where the backend holds it (twinsph/gauges.py): host
        arrays on the CPU backends, the resident device arrays on the GPU; any order."""

    def front_position(self) -> float:
        """The surge front: the largest x of a fluid particle with 3 or more fluid
        neighbours [m] (NaN if none)."""

    def fluid_neighbour_counts(self) -> np.ndarray:
        """(N,) fluid neighbours inside the support, scene order."""

    def derivatives(self) -> dict[str, np.ndarray]:
        """The last evaluation's rates (drho, acc, contact_acc, visc_max), scene order."""

    def neighbour_pairs(self) -> np.ndarray:
        """(P, 2) ordered pairs inside the support, scene indices (tests)."""

    # ------------------------------------------------------------------ checkpoints
    def restart_state(self) -> dict[str, np.ndarray]:
        """What a checkpoint holds beyond the particles and bodies to go on bit-identically."""

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        """Load restart_state() arrays back, after construction from the saved particles."""
