"""An estimate before the work: particles, memory, steps and time of a run, from the scene
alone (nothing is allocated), and the refusals it allows.

- particles: what twinsph/geometry.py builds, counted from the shapes without building them
  (`count_particles`);
- memory on the host: the scene's particle and body arrays (their fields in
  twinsph/particles.py) and, on the reference and parallel backends, the backend's own
  arrays, REFERENCE_BYTES_PER_PARTICLE (counted from a built ReferenceBackend, checked in
  tests/test_files_trust.py) and 8 bytes a cell; on the GPU the device bytes of
  twinsph/gpu/layout.py (`estimate_device_bytes`) and twice the scene's arrays on the host;
- steps: t_end / dt with dt = cfl h / c0 (capped by 0.125 h^2 / nu), the largest step the
  Monaghan & Kos (1999) condition allows (the flow's speed and forces only make it
  smaller): a lower bound;
- time: those steps times N times the ns per particle-step measured on each backend
  (NS_PER_PARTICLE_STEP, docs/steps/11-speed.md and benchmarks/results/scaling-*.json),
  up to twice the steps at the slow end.

`check_estimate` refuses a scene that cannot fit the host's available memory (or the
device's free memory) and, unless asked for, a run of more than MAX_STEPS steps.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass

from .geometry import count_particles
from .scene import Parameters, Scene

#: Host bytes per particle of the reference backend's own arrays (its copy of the particles
#: and bodies, rates, table links, integrator state), counted from a built backend of the
#: 2D and 3D dam break (330-336 and 430-438 B); the parallel backend's are within 3%.
REFERENCE_BYTES_PER_PARTICLE = {2: 311, 3: 414}
#: Host bytes per cell of the reference's table (head, int64).
REFERENCE_BYTES_PER_CELL = 8
#: Measured ns per particle-step (low, high) by backend and dimension: the reference on one
#: core (587 ns, 2D one-pass, to 2,873 ns, 2D at 1e6 particles; 3,421-21,739 ns in 3D:
#: scaling-reference-{2d,3d}-vm.json, cpu_speed), parallel on 2 cores (310-719 ns 2D), the
#: GPU (0.55 ns 2D with a table skin to 2.29 ns float64; 2.66-9 ns in 3D, H100/H200).
NS_PER_PARTICLE_STEP = {
    ("reference", 2): (550.0, 3000.0), ("reference", 3): (3000.0, 22000.0),
    ("parallel", 2): (300.0, 3000.0), ("parallel", 3): (1500.0, 22000.0),
    ("gpu", 2): (0.55, 2.3), ("gpu", 3): (2.7, 9.0),
}
#: The least wall time of a step whatever N [s]: the GPU's step is launch-bound below ~1e5
#: particles (0.31-0.33 ms, docs/steps/11-speed.md); on the 2-core development machine
#: (2026-12-22) a 103-particle dam break took 0.17 ms a step on the reference; the parallel
#: backend runs a scene that small on one thread, as the reference (cpu/backend.py).
LEAST_SECONDS_PER_STEP = {"reference": 1e-4, "parallel": 1e-4, "gpu": 3e-4}
#: Runs of more steps than this are refused unless asked for (`allow_long`, --allow-long).
MAX_STEPS = 10**8


@dataclass
class RunEstimate:
    """What a run will take, estimated before it starts (SI units, bytes)."""

    backend: str
    particles: int  # fluid + wall + body
    fluid: int
    wall: int
    body: int
    cells: int
    host_bytes: int
    host_available: int | None
    device_bytes: int | None
    device_free: int | None
    dt: float  # the largest time step the scene allows [s]
    steps: int  # to t_end, at least
    seconds: tuple[float, float]  # wall time, low and high

    def describe(self) -> str:
        memory = f"host ~{_size(self.host_bytes)}"
        if self.host_available is not None:
            memory += f" of {_size(self.host_available)} available"
        if self.device_bytes is not None:
            memory += f", device ~{_size(self.device_bytes)}"
            if self.device_free is not None:
                memory += f" of {_size(self.device_free)} free"
        low, high = self.seconds
        return (f"estimate: ~{self.particles} particles ({self.fluid} fluid, "
                f"{self.wall} wall, {self.body} body), {self.cells} cells; memory {memory}; "
                f">= {self.steps} steps (dt <= {self.dt:.3g} s); "
                f"{_duration(low)} to {_duration(high)} on {self.backend}")

    def as_dict(self) -> dict:
        return asdict(self)


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def _duration(seconds: float) -> str:
    for unit, scale in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.3g} s"


# ----------------------------------------------------------------- counting, not building
def _bounds(scene: Scene, params: Parameters) -> tuple[list[float], list[float]]:
    """The domain twinsph.geometry.default_domain would give, from the shapes' bounds."""
    if params.domain is not None:
        return list(params.domain[0]), list(params.domain[1])
    los, his = [], []
    for box in scene.fluid_boxes:
        los.append(box.lo), his.append(box.hi)
    for part in scene.fluid_particles:
        if len(part.x):
            los.append(part.x.min(axis=0).tolist()), his.append(part.x.max(axis=0).tolist())
    reach = scene.dx * (math.ceil(params.support / scene.dx) if params.boundary == "dbc" else 1)
    for tank in scene.tanks:
        los.append([a - reach for a in tank.lo]), his.append([b + reach for b in tank.hi])
    for spec in scene.bodies:
        r = spec.size[0] if spec.shape in ("circle", "sphere") else 0.5 * math.hypot(*spec.size)
        los.append([c - r for c in spec.center]), his.append([c + r for c in spec.center])
    if not los:
        return [0.0] * scene.dim, [scene.dx] * scene.dim
    lo = [min(p[a] for p in los) for a in range(scene.dim)]
    hi = [max(p[a] for p in his) for a in range(scene.dim)]
    extent = [max(b - a, scene.dx) for a, b in zip(lo, hi, strict=True)]
    margin = [2 * params.support + 0.1 * e for e in extent]
    lo = [a - m for a, m in zip(lo, margin, strict=True)]
    hi = [b + m for b, m in zip(hi, margin, strict=True)]
    hi[1] += 0.5 * extent[1]
    return lo, hi


def count_cells(scene: Scene, params: Parameters) -> int:
    """Cells of the neighbour table over the estimated domain (twinsph/grid.py's edge)."""
    lo, hi = _bounds(scene, params)
    edge = (params.support + params.skin) / params.cells_per_support
    return math.prod(max(1, math.ceil((b - a) / edge)) for a, b in zip(lo, hi, strict=True))


def scene_bytes_per_particle(dim: int) -> int:
    """Host bytes per particle of the scene's Particles and Bodies arrays
    (twinsph/particles.py): x, v, normal, tangent1, tangent2 and the four body-frame offsets
    (d float64 each), rho, p, m, spacing (2), kind, curved (int8) and body_id (int32)."""
    return 9 * dim * 8 + 3 * 8 + 2 * 8 + 1 + 1 + 4


def host_memory_available() -> int | None:
    """Bytes of memory the host can give now (MemAvailable), or None where not known."""
    try:
        with open("/proc/meminfo") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _device_estimate(scene: Scene, params: Parameters, n: int, n_boundary: int, cells: int,
                     precision: str | None) -> tuple[int, int | None]:
    import numpy as np

    from twinsph.gpu.layout import estimate_device_bytes, gather_mode, particle_fields

    real = np.float64 if precision == "float64" else np.float32
    fields = particle_fields(scene.dim, real, bool(scene.tanks or scene.bodies),
                             bool(scene.bodies), params.integrator, params.shifting,
                             params.density_method == "summation",
                             uniform_mass=len({b.density for b in scene.bodies}) <= 1,
                             frames_by_id=True, table_skin=params.skin > 0,
                             no_slip=params.boundary == "adami"
                             and params.wall_slip == "no-slip")
    needed = estimate_device_bytes(n, n_boundary, cells, fields, gather_mode(n))
    try:
        import cupy

        free = int(cupy.cuda.runtime.memGetInfo()[0])
    except Exception:  # no CuPy or no device here: the backend checks again when it starts
        free = None
    return needed, free


def estimate_run(scene: Scene, t_end: float, backend: str = "reference",
                 precision: str | None = None, params: Parameters | None = None) -> RunEstimate:
    """The `RunEstimate` of running `scene` to `t_end` [s] on `backend` ('reference',
    'parallel' or 'gpu', as resolved), computed from the shapes: nothing is allocated."""
    params = params or scene.resolve()
    counts = count_particles(scene, params)  # exact, from the shapes (twinsph/geometry.py)
    fluid, wall, body = counts["fluid"], counts["wall"], counts["body"]
    n = fluid + wall + body
    cells = count_cells(scene, params)
    dim = scene.dim
    device_bytes = device_free = None
    if backend == "gpu":
        host = 2 * n * scene_bytes_per_particle(dim)
        device_bytes, device_free = _device_estimate(scene, params, n, wall + body, cells,
                                                     precision)
    else:
        host = n * (scene_bytes_per_particle(dim) + REFERENCE_BYTES_PER_PARTICLE[dim])
        host += cells * REFERENCE_BYTES_PER_CELL
    dt = params.cfl * params.h / params.c0
    if params.nu > 0:
        dt = min(dt, 0.125 * params.h**2 / params.nu)
    steps = math.ceil(t_end / dt) if t_end > 0 else 0
    low_ns, high_ns = NS_PER_PARTICLE_STEP[(backend, dim)]
    evaluations = 2 if params.integrator == "predictor-corrector" else 1
    low = steps * n * low_ns * 1e-9
    high = 2 * steps * n * high_ns * evaluations * 1e-9
    least = LEAST_SECONDS_PER_STEP[backend]
    low = max(low, steps * least)
    high = max(high, 2 * steps * least * evaluations)
    return RunEstimate(backend=backend, particles=n, fluid=fluid, wall=wall, body=body,
                       cells=cells, host_bytes=int(host),
                       host_available=host_memory_available(), device_bytes=device_bytes,
                       device_free=device_free, dt=dt, steps=steps, seconds=(low, high))


def check_memory(estimate: RunEstimate) -> None:
    """ValueError if the scene cannot fit the host's available memory or the device's free
    memory, saying how much it needs and what to change."""
    if estimate.host_available is not None and estimate.host_bytes > estimate.host_available:
        raise ValueError(
            f"the scene is too large for this machine: ~{estimate.particles} particles and "
            f"{estimate.cells} cells need ~{_size(estimate.host_bytes)} of host memory, "
            f"{_size(estimate.host_available)} are available: use a larger dx (fewer "
            "particles) or a smaller domain")
    if (estimate.device_bytes is not None and estimate.device_free is not None
            and estimate.device_bytes > estimate.device_free):
        raise ValueError(
            f"the scene is too large for the device: ~{estimate.particles} particles need "
            f"~{_size(estimate.device_bytes)} of device memory, {_size(estimate.device_free)} "
            "are free: use a larger dx, precision='float32' or a smaller domain")


def check_estimate(estimate: RunEstimate, allow_long: bool = False,
                   max_steps: int | None = None) -> None:
    """`check_memory`, then refuse more than MAX_STEPS steps (at least `estimate.steps`, or
    `max_steps` where that is fewer) unless `allow_long`."""
    check_memory(estimate)
    steps = estimate.steps if max_steps is None else min(estimate.steps, max_steps)
    if steps > MAX_STEPS and not allow_long:
        raise ValueError(
            f"t_end needs at least {estimate.steps:.3g} steps (dt <= {estimate.dt:.3g} s), "
            f"more than the {MAX_STEPS:.0e} a run takes unless asked for "
            f"({_duration(estimate.seconds[0])} or more on {estimate.backend}): shorten "
            "t_end, coarsen dx, or pass allow_long=True (--allow-long)")
