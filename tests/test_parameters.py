"""The scheme's parameters in groups (twinsph/parameters.py): every public name in exactly one
group, each group checking its own values, `Parameters` read by the flat names, its flat
record read back by the checkpoint loader (also one of an earlier version), and the README
listing the advanced ones apart."""

from __future__ import annotations

import dataclasses
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.checkpoint import read_checkpoint, write_checkpoint
from twinsph.parameters import ADVANCED, GROUPS, OWNER, PARAMETER_DOCS, Parameters
from twinsph.scene import Scene

ROOT = Path(__file__).resolve().parents[1]

#: One value per parameter that its group refuses.
BAD = {
    "rho0": -1.0, "c0": 0.0, "gamma": 0.5, "p_background": -1.0,
    "gravity": (1.0,), "u_ref": -2.0,
    "kernel": "gauss", "h_over_dx": 4.0,
    "alpha": -0.1, "nu": "0",
    "density_method": "sum", "delta": 1.5, "delta_method": "lagged", "delta_lagged": "yes",
    "shifting": 1, "density_band": 1.0,
    "integrator": "euler", "cfl": 1.5, "damping_time": -1.0,
    "periodic": (2,), "domain": 5, "on_leave": "keep",
    "boundary": "ghost", "wall_slip": "partial-slip",
    "cells_per_support": 4, "table_skin": 0.5,
}


def test_every_parameter_belongs_to_exactly_one_group():
    owners = {name: [attr for attr, group in GROUPS.items() if name in group.DOCS]
              for name in PARAMETER_DOCS}
    assert {name: len(attrs) for name, attrs in owners.items()} == dict.fromkeys(owners, 1)
    assert sum(len(group.DOCS) for group in GROUPS.values()) == len(PARAMETER_DOCS)
    for attr, group in GROUPS.items():
        # a group's documented names are the values it holds, and its advanced ones are its own
        assert {f.name for f in dataclasses.fields(group)} == set(group.DOCS), attr
        assert group.ADVANCED <= set(group.DOCS), attr
    assert set(BAD) == set(PARAMETER_DOCS)  # a new parameter needs a bad value below


@pytest.mark.parametrize("name", list(PARAMETER_DOCS))
def test_each_group_refuses_a_bad_value_of_its_own_field(name):
    value = BAD[name]
    group = GROUPS[OWNER[name]]
    named = re.escape(f"{name}={value!r} is not valid: ")
    with pytest.raises(ValueError, match="^" + named):
        group.check(name, value, 2)
    with pytest.raises(ValueError, match="^" + named):  # the scene asks the same group
        Scene(2, 0.05, **{name: value})


def _scene() -> Scene:
    scene = Scene(2, 0.05, delta_method="fourtakas", table_skin=0.2, cells_per_support=2)
    scene.add_tank((0.0, 0.0), (1.0, 0.5))
    scene.add_fluid_box((0.0, 0.0), (0.4, 0.3), hydrostatic=True)
    return scene


def test_parameters_read_each_flat_name_from_its_group():
    params = _scene().resolve()
    for name in PARAMETER_DOCS:
        assert getattr(params, name) == getattr(getattr(params, OWNER[name]), name), name
    assert params.cfl is params.integration.cfl and params.table_skin == 0.2
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.cfl = 0.1
    assert not set(PARAMETER_DOCS) & {f.name for f in dataclasses.fields(Parameters)}


def test_the_flat_record_is_every_name_once_and_builds_the_same_parameters():
    params = _scene().resolve()
    record = json.loads(json.dumps(params.as_flat()))  # as a checkpoint's header holds it
    assert sorted(record) == sorted({*PARAMETER_DOCS, "dim", "dx", "h", "derived"})
    record["gravity"], record["periodic"] = tuple(record["gravity"]), tuple(record["periodic"])
    again = Parameters.from_flat(**record)
    assert again == params and again.as_dict() == params.as_dict()
    assert list(params.as_dict()) == [n for n in Parameters.RECORD_NAMES if n != "derived"] + [
        "B", "derived_defaults"]


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> tuple[Path, twinsph.Simulation]:
    # with the walls and the diffusion of the versions before `boundary` and `delta_method`
    # were parameters: a checkpoint they wrote loads as what they ran
    scene = cases.get("dam-break", dim=2, dx=0.146 / 8, boundary="repulsive",
                      delta_method="molteni")
    sim = twinsph.Simulation(scene, backend="reference")
    return write_checkpoint(tmp_path_factory.mktemp("ckpt") / "checkpoint.npz", sim), sim


def _without(source: Path, target: Path, names: list[str]) -> Path:
    """A copy of checkpoint `source` whose recorded parameters lack `names`."""
    with np.load(source) as data:
        content = {name: data[name] for name in data.files}
    header = json.loads(str(content.pop("meta")))
    for name in names:
        del header["parameters"][name]
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(header)), **content)
    target.write_bytes(buffer.getvalue())
    return target


def test_parameters_round_trip_through_the_checkpoint_loader(checkpoint):
    path, sim = checkpoint
    loaded = read_checkpoint(path)["params"]
    assert loaded == sim.params
    assert json.dumps(loaded.as_dict()) == json.dumps(sim.params.as_dict())  # run.json's


def test_a_checkpoint_without_the_later_parameters_loads_with_their_defaults(checkpoint,
                                                                             tmp_path):
    path, sim = checkpoint
    later = ["delta_method", "delta_lagged", "boundary", "cells_per_support", "table_skin",
             "wall_slip"]
    loaded = read_checkpoint(_without(path, tmp_path / "old.npz", later))["params"]
    assert [getattr(loaded, n) for n in later] == ["molteni", False, "repulsive", 1, 0.0, None]
    assert loaded == sim.params  # the dam break with those walls runs at those defaults
    with pytest.raises(ValueError, match="its parameters are incomplete .*'cfl'"):
        read_checkpoint(_without(path, tmp_path / "no_cfl.npz", ["cfl"]))


def _readme_tables() -> list[list[str]]:
    """The parameter names (in backticks, first column) of each table of the README's
    'Physics defaults' section."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Physics defaults", 1)[1].split("\n## ", 1)[0]
    tables = re.split(r"\n\s*\n", section)
    return [re.findall(r"`(\w+)`", " ".join(line.split("|")[1] for line in table.splitlines()
                                             if line.startswith("| `")))
            for table in tables if "| parameter |" in table]


def test_the_readme_lists_every_parameter_once_the_advanced_ones_apart():
    common, advanced = _readme_tables()
    assert sorted(common + advanced) == sorted(PARAMETER_DOCS)
    assert set(advanced) == ADVANCED
