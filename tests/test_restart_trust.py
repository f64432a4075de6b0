"""Checkpoints that say what they are, refuse damage before any work, and restarts that go
on with the checkpoint's scene only (reference backend, a 103-particle dam break)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.checkpoint import read_checkpoint
from twinsph.cli import main

DX = 0.0365
COARSE = ["--dx", str(DX), "--no-progress"]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> Path:
    """A CLI run of the dam break that writes a checkpoint: its folder."""
    out = tmp_path_factory.mktemp("first")
    assert main(["run", "dam-break", *COARSE, "--t-end", "0.01", "--checkpoint-interval",
                 "0.005", "--out", str(out)]) == 0
    return out


def _rewrite(source: Path, target: Path, meta=None, **arrays) -> Path:
    """A copy of the checkpoint `source` with its header updated by `meta` and the named
    arrays ('particles.v', ...) replaced."""
    with np.load(source) as data:
        content = {name: data[name] for name in data.files}
    header = json.loads(str(content.pop("meta")))
    header.update(meta or {})
    content.update({k.replace("__", "."): v for k, v in arrays.items()})
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(header)), **content)
    target.write_bytes(buffer.getvalue())
    return target


def test_checkpoint_holds_its_scene_case_parameters_and_versions(first_run):
    from twinsph.checkpoint import scene_record

    saved = read_checkpoint(first_run / "checkpoint.npz")
    meta = saved["meta"]
    assert meta["case"] == "dam-break" and meta["case_parameters"] == {"dx": DX}
    assert set(meta["versions"]) >= {"twinsph", "numpy", "numba", "python"}
    assert meta["git_commit"]
    scene = cases.get("dam-break", dim=2, dx=DX)
    assert meta["scene"] == scene_record(scene)[0]
    assert scene_record(saved["scene"])[0] == meta["scene"]  # the scene rebuilds from it


# every kind of damage a checkpoint's header or arrays can carry, and the words that name it
def _damaged(source: Path, tmp: Path) -> dict[str, tuple[Path, str]]:
    with np.load(source) as data:
        v, x, rho, kind = (data[f"particles.{k}"] for k in ("v", "x", "rho", "kind"))
        acc = data["backend.acc"]
    x_nan = x.copy()
    x_nan[3, 0] = np.nan
    kind_bad = kind.copy()
    kind_bad[5] = 7
    return {
        "t=NaN": (_rewrite(source, tmp / "a.npz", {"t": float("nan")}), "t=nan"),
        "dt=-1": (_rewrite(source, tmp / "b.npz", {"dt": -1.0}), "dt=-1.0"),
        "dt=0": (_rewrite(source, tmp / "c.npz", {"dt": 0.0}), "dt=0.0"),
        "steps=-3": (_rewrite(source, tmp / "d.npz", {"steps": -3}), "steps=-3"),
        "steps=2.5": (_rewrite(source, tmp / "e.npz", {"steps": 2.5}), "steps=2.5"),
        "t as text": (_rewrite(source, tmp / "f.npz", {"t": "0.01"}), "t='0.01'"),
        "v with 10 rows": (_rewrite(source, tmp / "g.npz", particles__v=v[:10]),
                           "particles.v has shape (10, 2)"),
        "x with NaN": (_rewrite(source, tmp / "h.npz", particles__x=x_nan),
                       "particles.x[3]"),
        "rho as float32": (_rewrite(source, tmp / "i.npz",
                                    particles__rho=rho.astype(np.float32)),
                           "particles.rho has dtype float32"),
        "kind 7": (_rewrite(source, tmp / "j.npz", particles__kind=kind_bad),
                   "particles.kind[5] = 7"),
        "acc with Inf": (_rewrite(source, tmp / "k.npz",
                                  backend__acc=np.full_like(acc, np.inf)), "backend.acc"),
        "acc with 3 rows": (_rewrite(source, tmp / "l.npz", backend__acc=acc[:3]),
                            "backend.acc has shape (3, 2)"),
        "dx=-1": (_rewrite(source, tmp / "m.npz",
                           {"parameters": {**json.loads(str(np.load(source)["meta"]))[
                               "parameters"], "dx": -1.0}}), "parameters.dx=-1.0"),
        "domain of 3 coordinates": (_rewrite(source, tmp / "n.npz",
                                             {"domain": [[0, 0, 0], [1, 1, 1]]}), "domain="),
    }


def test_every_kind_of_damaged_checkpoint_is_a_value_error_before_any_work(
        first_run, tmp_path, monkeypatch):
    def no_backend(*args, **kwargs):
        raise AssertionError("a backend was made from a damaged checkpoint")

    monkeypatch.setattr("twinsph.driver.make_backend", no_backend)
    for kind, (path, words) in _damaged(first_run / "checkpoint.npz", tmp_path).items():
        with pytest.raises(ValueError, match="is not valid") as error:
            twinsph.Simulation.from_checkpoint(path)
        assert words in str(error.value), (kind, str(error.value))


def test_damaged_checkpoint_is_one_line_exit_2_on_the_command_line(first_run, tmp_path, capsys):
    path = _rewrite(first_run / "checkpoint.npz", tmp_path / "nan.npz", {"t": float("nan")})
    assert main(["run", "dam-break", *COARSE, "--restart", str(path), "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "t=nan" in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize(
    ("arguments", "words"),
    [
        (["water-entry"], "the checkpoint is of case 'dam-break'"),
        (["dam-break", "--dx", "0.02"], "dx=0.02 is not valid with --restart"),
        (["dam-break", "--set", "alpha=0.5"], "scene.parameters.alpha is 0.5 here but not set"),
        (["dam-break", "--dim", "3"], "the checkpoint is 2D"),
        (["dam-break", "--set", "tank_length=1.0"], "scene.tanks[0].hi[0] is 1.0 here"),
    ],
)
def test_restart_with_another_case_or_parameters_is_refused(first_run, tmp_path, capsys,
                                                            arguments, words):
    code = main(["run", *arguments, "--no-progress", "--restart",
                 str(first_run / "checkpoint.npz"), "--out", str(tmp_path / "out")])
    assert code == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "out" / "run.json").exists()


def test_simulate_restart_with_another_scene_or_case_is_refused(first_run):
    path = first_run / "checkpoint.npz"
    with pytest.raises(ValueError, match="checkpoint is of case 'dam-break'"):
        twinsph.simulate(None, backend="reference", t_end=0.02, progress=False, restart=path,
                         case="water-entry")
    other = cases.get("dam-break", dim=2, dx=DX, alpha=0.3)
    with pytest.raises(ValueError, match="scene.parameters.alpha"):
        twinsph.simulate(other, backend="reference", t_end=0.02, progress=False,
                         restart=path)


def test_restart_records_where_it_came_from_and_counts_its_own_steps(first_run, tmp_path):
    path = first_run / "checkpoint.npz"
    saved_step = read_checkpoint(path)["meta"]["steps"]
    out = tmp_path / "second"
    result = twinsph.simulate(None, backend="reference", t_end=1.0, progress=False,
                              restart=path, out=out, max_steps=2)
    record = json.loads((out / "run.json").read_text())
    assert record["restarted_from"]["path"] == str(path)
    assert record["restarted_from"]["step"] == saved_step
    assert record["case"] == "dam-break"  # the checkpoint's, not given again
    assert record["steps"] == saved_step + 2 and record["steps_this_run"] == 2
    assert result.steps_run == 2
    n = record["particle_counts"]["total"]
    # this run's 2 steps took its whole wall time (less compilation): not divided over all
    own = record["ns_per_particle_step"] * 1e-9 * n * record["steps_this_run"]
    assert 0.5 * record["wall_time_s"] <= own <= record["wall_time_s"] * (1 + 1e-9)


def test_restart_with_the_same_case_and_no_parameters_goes_on(first_run, tmp_path):
    out = tmp_path / "second"
    assert main(["run", "dam-break", "--no-progress", "--t-end", "0.015", "--restart",
                 str(first_run / "checkpoint.npz"), "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["dx"] == DX and record["case_parameters"] == {"dx": DX}
    assert record["simulated_time"] >= 0.015 and record["status"] == "finished"


@pytest.mark.parametrize("name", cases.names())
@pytest.mark.parametrize("dim", [2, 3])
def test_every_case_scene_rebuilds_from_its_record(name, dim):
    from twinsph.checkpoint import scene_from_record, scene_record

    try:
        scene = cases.get(name, dim=dim)
    except ValueError:
        pytest.skip(f"{name} has no {dim}D form")
    record, arrays = scene_record(scene)
    rebuilt = scene_from_record(record, {k.removeprefix("scene."): v for k, v in arrays.items()})
    assert scene_record(rebuilt)[0] == record
    assert rebuilt.resolve() == scene.resolve()
