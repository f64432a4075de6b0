"""Timing a full time step and its stages on either backend, the device's queue included.

Reference: each step is timed on the host clock (the stages run synchronously), the stage
times are the driver's own `stage_times`.

GPU: a step only enqueues work, so a host clock around it measures the host. The step time
is taken between two CUDA events around a batch of steps (the device's whole queue is
inside) after warm-up, the median of a few batches. The batch runs as the driver's time
loop runs it (`Simulation._advance`: replays of a captured CUDA graph of two steps where
the backend makes one, gpu/graph.py, small scenes; eager steps otherwise). The host's own
time to issue a batch (`host_enqueue_s_per_step`) says whether the host could be what sets
the pace. Stage times come from a second, separate batch of eager steps in which every
stage call (and `time_step`) is wrapped in a pair of CUDA events, read after the device
has synchronised; they are kept apart from the step timing because recording events costs
host time, and a graph replay has no stages to wrap. Their sum can exceed an (eager or
replayed) step: where the host is slower than the card, each stage's events also hold the
card's wait for the host.
"""

from __future__ import annotations

import statistics
import time

from twinsph import Simulation
from twinsph.plan import STAGES

#: The backend methods a step calls: the stages of the plans (compute_rates: the one-pass
#: integrator's), and the time step.
TIMED_CALLS = (*STAGES, "compute_rates", "time_step")


def build(scene, backend: str, precision: str | None = None) -> Simulation:
    """A Simulation of `scene`; on the GPU, with the device idle afterwards."""
    sim = Simulation(scene, backend=backend, precision=precision)
    synchronize(sim)
    return sim


def synchronize(sim: Simulation) -> None:
    """Wait for the device (no-op on the reference)."""
    if sim.backend_name == "gpu":
        import cupy

        cupy.cuda.Device().synchronize()


def device_bytes_in_use() -> int:
    """Bytes of live arrays in CuPy's default memory pool (not the blocks it keeps cached
    for reuse, such as a finished sort's work space)."""
    import cupy

    return int(cupy.get_default_memory_pool().used_bytes())


def device_bytes_reserved() -> int:
    """Bytes CuPy's default memory pool holds on the device: live arrays and cached free
    blocks. Read after some steps, it is the footprint the steps needed at their peak
    (the sort's work space included), the figure a card must have free."""
    import cupy

    return int(cupy.get_default_memory_pool().total_bytes())


def _reference_steps(sim: Simulation, min_time: float, max_steps: int, warmup: int) -> dict:
    for _ in range(warmup):
        sim.step()
    before = dict(sim.stage_times)
    per_step: list[float] = []
    cpu_per_step: list[float] = []
    while len(per_step) < 2 or (sum(per_step) < min_time and len(per_step) < max_steps):
        start, cpu_start = time.perf_counter(), time.process_time()
        sim.step()
        per_step.append(time.perf_counter() - start)
        cpu_per_step.append(time.process_time() - cpu_start)
    steps = len(per_step)
    stages = {k: (sim.stage_times[k] - before[k]) / steps
              for k in dict.fromkeys((*STAGES, *sim.plan.stages))}
    stages["time_step"] = max(0.0, statistics.mean(per_step) - sum(stages.values()))
    # the process's CPU time too: on a machine shared with other work the wall clock also
    # holds the time the scheduler gave to others (one thread: CPU time ~ wall time alone)
    return {"seconds_per_step": statistics.median(per_step), "samples_s": per_step,
            "cpu_seconds_per_step": statistics.median(cpu_per_step),
            "steps_per_sample": 1, "stage_seconds_per_step": stages,
            "stage_clock": "host perf_counter around each stage (driver stage_times); "
                           "time_step: the rest of the step"}


def advance(sim: Simulation, steps: int) -> None:
    """`steps` steps as the driver's loop takes them (graph replays where there are)."""
    run = getattr(sim, "_advance", None)
    if run is not None:
        run(steps)
        return
    for _ in range(steps):
        sim.step()


def uses_graphs(sim: Simulation) -> bool:
    """Whether the steps of `sim` are replays of a captured CUDA graph."""
    graph = getattr(sim, "_step_graph", None)
    return bool(graph) and getattr(graph, "graph", None) is not None


def _gpu_batch(sim: Simulation, steps: int) -> tuple[float, float]:
    """(device seconds per step between CUDA events, host seconds per step to issue)."""
    import cupy

    start, end = cupy.cuda.Event(), cupy.cuda.Event()
    start.record()  # on the legacy default stream, which a graph's blocking stream joins
    t0 = time.perf_counter()
    advance(sim, steps)
    issued = time.perf_counter() - t0
    end.record()
    end.synchronize()
    return cupy.cuda.get_elapsed_time(start, end) * 1e-3 / steps, issued / steps


def gpu_stage_times(sim: Simulation, steps: int) -> dict[str, float]:
    """Seconds per step of each stage on the device, from CUDA events around every call."""
    import cupy

    backend = sim.backend
    pending: list[tuple[str, object, object]] = []
    originals = {name: getattr(backend, name) for name in TIMED_CALLS}

    def wrap(name, method):
        def timed(*args):
            start, end = cupy.cuda.Event(), cupy.cuda.Event()
            start.record()
            out = method(*args)
            end.record()
            pending.append((name, start, end))
            return out
        return timed

    for name, method in originals.items():
        setattr(backend, name, wrap(name, method))
    try:
        for _ in range(steps):
            sim.step()
        cupy.cuda.Device().synchronize()
    finally:
        for name in originals:
            delattr(backend, name)  # the class's methods show through again
    totals = {name: 0.0 for name in TIMED_CALLS}
    for name, start, end in pending:
        totals[name] += cupy.cuda.get_elapsed_time(start, end) * 1e-3
    return {name: total / steps for name, total in totals.items()}


def _gpu_steps(sim: Simulation, min_time: float, warmup: int, repeats: int) -> dict:
    # CuPy's pool, compiled kernels, the card's clocks; the second call captures the step
    # graph where the backend makes one (the driver's first call is eager)
    advance(sim, warmup // 2)
    advance(sim, warmup - warmup // 2)
    synchronize(sim)
    probe, _ = _gpu_batch(sim, 6)
    batch = 2 * max(3, min(250, int(min_time / repeats / max(probe, 1e-6) / 2)))  # even
    samples, enqueue = [], []
    for _ in range(repeats):
        device, host = _gpu_batch(sim, batch)
        samples.append(device)
        enqueue.append(host)
    stages = gpu_stage_times(sim, max(3, batch // 2))
    sim._read_clock()
    sim._check()  # a fault in the timed steps would make the timing meaningless
    return {"seconds_per_step": statistics.median(samples), "samples_s": samples,
            "steps_per_sample": batch, "cuda_graphs": uses_graphs(sim),
            "host_enqueue_s_per_step": statistics.median(enqueue),
            "stage_seconds_per_step": stages,
            "stage_clock": "CUDA events around each stage call, separate batch, device "
                           "synchronised before reading"}


def time_steps(sim: Simulation, min_time: float = 1.0, max_steps: int = 200,
               warmup: int | None = None, repeats: int = 5) -> dict:
    """Time full steps of `sim` (see the module docstring) for at least `min_time` seconds
    (the reference: at least 2 steps, at most `max_steps`). Returns seconds per step (the
    median), its samples, per-stage seconds per step and, on the GPU, the host's issue time."""
    if sim.backend_name == "gpu":
        return _gpu_steps(sim, min_time, 20 if warmup is None else warmup, repeats)
    return _reference_steps(sim, min_time, max_steps, 1 if warmup is None else warmup)
