"""Two time steps captured as one CUDA graph, so that small scenes are not launch-bound.

A time step issues about twenty launches from Python (the stages' kernels, the sort, the
clock arithmetic); below a few 1e5 particles the card finishes each before the host has
issued the next, and the step costs the host's ~0.3 ms whatever the size. CUDA graphs
(CuPy stream capture) record the launches of a step once and replay them with one call.

What makes a replay equal to the eager steps it was captured from:
- the driver's own step is what is captured (`Simulation.step`, twice), so the graph runs
  the same kernels with the same arguments in the same order;
- two steps, because each 'double' sort gathers the state into the other buffer of each
  pair (gpu/state.py): after two steps every gathered array is back in the buffer it
  started in (the recomputed arrays, and every array of a 'scratch' gather, have one
  buffer and never move);
- the step's loop-carried handles (the clock, dt) are new device scalars after each step;
  the capture ends by copying them into the buffers the first step read, so every replay
  reads the previous replay's results;
- every allocation made while capturing (sort temporaries, scalars) is kept alive as long
  as the graph, so no later allocation can be handed memory the graph still writes.
Nothing executes during a capture, so the host-side state the capture touched (step count,
stage timers, buffer roles, handles) is put back afterwards; the caller then launches it.
"""

from __future__ import annotations

import warnings

#: At and above this many particles a step's kernels outlast the host's launch time, so a
#: graph gains nothing and its kept temporaries (~0.1 kB a particle) would only cost memory.
GRAPH_MAX_PARTICLES = 500_000
STEPS_PER_GRAPH = 2


def graphs_enabled(n_particles: int, asked: bool) -> bool:
    """Graphs only where asked for (Simulation(cuda_graphs=True)) and below
    GRAPH_MAX_PARTICLES.

    Off by default: they gained 8-11% on an H100 (docs/decisions.md, *CUDA graphs*), and
    the version measured there read a stale clock and dt after eager steps (fixed in
    `launch`)."""
    return asked and n_particles < GRAPH_MAX_PARTICLES


class StepGraph:
    """STEPS_PER_GRAPH driver steps recorded once (`capture`) and replayed (`launch`)."""

    def __init__(self, state) -> None:
        import cupy

        self.state = state
        self.steps = STEPS_PER_GRAPH
        # A blocking stream: work on the legacy default stream (the host reads, eager
        # steps) stays ordered with the replays.
        self.stream = cupy.cuda.Stream(non_blocking=False)
        self.graph = None
        self.parity = None  # the buffer roles the graph was captured with
        self.kept: list = []
        self.failure: str | None = None
        self.launches = 0
        self.clock = self.dt = None  # the loop-carried buffers the graph reads and writes

    def matches(self) -> bool:
        """Whether the state's buffers play the roles they had when the graph was captured
        (an odd number of eager steps since swaps them)."""
        return self.graph is not None and self.state.parity == self.parity

    def capture(self, sim) -> bool:
        """Record STEPS_PER_GRAPH of `sim`'s steps; False (and `failure` says why) if the
        capture failed, in which case the run goes on with eager steps."""
        import cupy

        state = self.state
        saved = (sim._clock, sim._dt, sim.steps, dict(sim.stage_times), state.front,
                 state.back, state.parity)
        pool = cupy.get_default_memory_pool()
        kept = []

        def keep_alive(size):
            memory = pool.malloc(size)
            kept.append(memory)
            return memory

        graph = None
        cupy.cuda.set_allocator(keep_alive)
        try:
            with self.stream:
                self.stream.begin_capture()
                try:
                    for _ in range(STEPS_PER_GRAPH):
                        sim.step()
                    saved[0][...] = sim._clock  # loop-carried: the next replay reads them
                    saved[1][...] = sim._dt
                finally:
                    graph = self.stream.end_capture()
        except Exception as error:  # a launch or an API call that capture does not allow
            self.failure = f"{type(error).__name__}: {error}"
            warnings.warn(f"CUDA graph capture failed, running eager steps ({self.failure})",
                          RuntimeWarning, stacklevel=2)
            graph = None
        finally:
            cupy.cuda.set_allocator(pool.malloc)
            (sim._clock, sim._dt, sim.steps, stage_times, state.front, state.back,
             state.parity) = saved
            sim.stage_times.clear()
            sim.stage_times.update(stage_times)
        if graph is None:
            return False
        graph.upload(self.stream)
        self.graph, self.parity, self.kept = graph, state.parity, kept
        self.clock, self.dt = saved[0], saved[1]
        return True

    def launch(self, sim) -> None:
        """Run the recorded steps once more (asynchronously, on the graph's stream).

        Eager steps since the last replay left the clock and dt in new device scalars:
        their values are copied into the buffers the graph reads (on the device, ordered
        before the replay) and the driver's handles pointed back at those buffers."""
        if sim._clock is not self.clock:
            self.clock[...] = sim._clock
            sim._clock = self.clock
        if sim._dt is not self.dt:
            self.dt[...] = sim._dt
            sim._dt = self.dt
        self.graph.launch(self.stream)
        self.launches += 1
