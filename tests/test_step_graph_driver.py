"""The driver's side of step graphs (gpu/graph.py), on the reference with a stand-in graph:
replays and eager steps add up to the steps asked for, and the run is the same run."""

from __future__ import annotations

import numpy as np

from twinsph import Simulation, cases


class ReplayByHand:
    """A stand-in for gpu.graph.StepGraph: 'replaying' runs the driver's steps eagerly;
    its buffer roles match only every other time, as after an odd eager step."""

    steps = 2

    def __init__(self, sim_box):
        self.sim_box, self.graph, self.failure = sim_box, None, None
        self.launches = self.checks = 0

    def capture(self, sim):
        self.graph = "captured"
        return True

    def matches(self):
        self.checks += 1
        return self.checks % 3 != 0

    def launch(self, sim_now):
        sim = self.sim_box[0]
        for _ in range(self.steps):
            sim.step()
        sim.steps -= self.steps  # the driver counts the replayed steps itself
        self.launches += 1


def test_replays_and_eager_steps_make_the_same_run():
    runs = []
    for with_graph in (True, False):
        sim = Simulation(cases.get("dam-break", 2, dx=0.146 / 6), backend="reference")
        if with_graph:
            box = [sim]
            sim.backend.step_graph = lambda box=box: ReplayByHand(box)
            sim.backend.read_interval = 50  # the GPU's: the host looks every 50 steps
        sim.run(1e9, max_steps=137, progress=False)
        runs.append(sim)
    graphed, eager = runs
    assert graphed._step_graph.launches > 0 and eager._step_graph is False
    assert graphed.steps == eager.steps == 137
    assert graphed.t == eager.t
    assert np.array_equal(graphed.backend.particles.x, eager.backend.particles.x)
    assert "graph_replays" in graphed.stage_times
