"""Checkpoints: a run restarted mid-run ends bit-identical to the uninterrupted run (reference
backend); broken or foreign checkpoint files give a clear error."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.checkpoint import read_checkpoint, write_checkpoint


def _assert_same_state(a: twinsph.Simulation, b: twinsph.Simulation) -> None:
    pa, ba = a.backend.state()
    pb, bb = b.backend.state()
    for f in fields(pa):
        assert np.array_equal(getattr(pa, f.name), getattr(pb, f.name)), f.name
    for f in fields(ba):
        assert np.array_equal(getattr(ba, f.name), getattr(bb, f.name)), f.name
    assert (a.t, a.dt, a.steps) == (b.t, b.dt, b.steps)


@pytest.mark.parametrize("integrator,walls", [
    ("verlet", {}), ("predictor-corrector", {}),
    # walls and a ball that carry pressure: the ball's extrapolated pressure needs its last
    # acceleration, rebuilt from the loads the checkpoint keeps
    ("verlet", {"boundary": "adami"}),
    ("predictor-corrector", {"boundary": "adami", "wall_slip": "no-slip"})])
def test_restart_mid_run_with_a_moving_body_ends_bit_identical(tmp_path, integrator, walls):
    scene = cases.get("water-entry", dim=2, dx=0.11 / 6, integrator=integrator, **walls)
    whole = twinsph.Simulation(scene, backend="reference")
    whole.run(1.0, progress=False, max_steps=120)

    first = twinsph.Simulation(scene, backend="reference")
    first.run(1.0, progress=False, max_steps=60)
    assert abs(first.backend.bodies.velocity[0, 1]) > 0.1  # the ball is moving
    path = write_checkpoint(tmp_path / "checkpoint.npz", first)
    second = twinsph.Simulation.from_checkpoint(path)
    second.run(1.0, progress=False, max_steps=60)
    _assert_same_state(whole, second)


def test_simulate_writes_checkpoints_and_restart_reaches_the_same_end(tmp_path):
    scene = cases.get("dam-break", dim=2, dx=0.146 / 8)
    end = 0.02
    whole = twinsph.simulate(scene, backend="reference", t_end=end, progress=False)
    run = tmp_path / "run"
    twinsph.simulate(scene, backend="reference", t_end=end / 2, progress=False, out=run,
                     checkpoint_interval=end / 4)
    saved = read_checkpoint(run / "checkpoint.npz")
    assert 0 < saved["meta"]["t"] <= end / 2 + 1e-3
    resumed = twinsph.simulate(None, backend="reference", t_end=end, progress=False,
                               restart=run / "checkpoint.npz")
    # the reference looks at the clock every step, so sampling does not change the steps
    assert resumed.steps == whole.steps and resumed.t == whole.t
    assert np.array_equal(resumed.x, whole.x) and np.array_equal(resumed.v, whole.v)
    assert not list(run.glob("*.tmp"))  # atomic writes leave no temporary files


def test_truncated_checkpoint_is_refused_with_a_clear_error(tmp_path):
    scene = cases.get("dam-break", dim=2, dx=0.146 / 8)
    sim = twinsph.Simulation(scene, backend="reference")
    path = write_checkpoint(tmp_path / "checkpoint.npz", sim)
    data = path.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or not a twinsph checkpoint"):
        twinsph.Simulation.from_checkpoint(cut)


def test_foreign_or_missing_checkpoint_is_refused_with_a_clear_error(tmp_path):
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(ValueError, match="no twinsph header"):
        twinsph.Simulation.from_checkpoint(foreign)
    with pytest.raises(ValueError, match="no such file"):
        twinsph.Simulation.from_checkpoint(tmp_path / "absent.npz")


def test_ctrl_c_mid_step_keeps_a_checkpoint_of_whole_steps_that_restarts_bit_identical(
        tmp_path, monkeypatch):
    """Ctrl-C pressed inside a step (between its kick and drift) is taken when the step is
    done: the last checkpoint holds whole steps, and a restart from it ends bit-identical
    to the uninterrupted run."""
    import os
    import signal

    scene = cases.get("water-entry", dim=2, dx=0.11 / 6)
    whole = twinsph.Simulation(scene, backend="reference")
    whole.run(1.0, progress=False, max_steps=80)

    stage = twinsph.Simulation._stage
    pressed = []

    def stage_with_ctrl_c(self, name, *args):
        if name == "advect" and self.steps == 40 and not pressed:  # the kick of step 41
            pressed.append(True)
            os.kill(os.getpid(), signal.SIGINT)
        stage(self, name, *args)

    monkeypatch.setattr(twinsph.Simulation, "_stage", stage_with_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        twinsph.simulate(scene, backend="reference", t_end=1.0, out=tmp_path / "run",
                         progress=False, max_steps=80, checkpoint_interval=10.0)
    monkeypatch.undo()
    assert pressed
    path = tmp_path / "run" / "checkpoint.npz"
    assert read_checkpoint(path)["meta"]["steps"] == 41
    rest = twinsph.Simulation.from_checkpoint(path)
    rest.run(1.0, progress=False, max_steps=39)
    _assert_same_state(whole, rest)
