"""twinsph: weakly compressible SPH, a serial Numba oracle and a CuPy GPU mirror.

Public API: `Scene` (the scene model, SI units), `simulate` (run a scene on a backend),
`twinsph.cases` (the shipped scenes).
"""

__version__ = "0.1.0"

from .driver import Simulation, SimulationResult, simulate  # noqa: E402
from .faults import SimulationFault  # noqa: E402
from .scene import PARAMETER_DOCS, Scene  # noqa: E402

__all__ = ["Scene", "Simulation", "SimulationResult", "SimulationFault", "simulate",
           "PARAMETER_DOCS", "__version__"]
