"""ParaView output: .vtu files written with pyevtk read back with meshio (another reader)
hold the snapshot's values; the .pvd lists every snapshot at its time; `twinsph vtk`
converts a run's existing snapshots."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.cli import main
from twinsph.paraview import write_vtu

meshio = pytest.importorskip("meshio")

SHORT = dict(backend="reference", t_end=0.02, progress=False, output_interval=0.01)


def random_snapshot(n: int, dim: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "t": 0.125,
        "x": rng.normal(size=(n, dim)),
        "v": rng.normal(size=(n, dim)),
        "rho": 1000.0 + rng.normal(size=n),
        "p": 1e3 * rng.normal(size=n),
        "kind": rng.integers(0, 4, n).astype(np.int8),
        "body_id": rng.integers(-1, 3, n).astype(np.int32),
        "surface": rng.integers(0, 2, n).astype(np.int8),
    }


def assert_vtu_holds(path, snapshot) -> None:
    """meshio's reading of `path` equals the snapshot, value for value."""
    mesh = meshio.read(path)
    n, dim = snapshot["x"].shape
    assert mesh.points.shape == (n, 3)
    np.testing.assert_array_equal(mesh.points[:, :dim], snapshot["x"])
    np.testing.assert_array_equal(mesh.points[:, dim:], 0.0)
    data = mesh.point_data
    np.testing.assert_array_equal(data["velocity"][:, :dim], snapshot["v"])
    np.testing.assert_array_equal(data["velocity"][:, dim:], 0.0)
    np.testing.assert_array_equal(data["pressure"].ravel(), snapshot["p"])
    np.testing.assert_array_equal(data["density"].ravel(), snapshot["rho"])
    np.testing.assert_array_equal(data["kind"].ravel(), snapshot["kind"])
    np.testing.assert_array_equal(data["body_id"].ravel(), snapshot["body_id"])
    if "surface" in snapshot:
        np.testing.assert_array_equal(data["surface"].ravel(), snapshot["surface"])
    assert [block.type for block in mesh.cells] == ["vertex"]


@pytest.mark.parametrize("dim", [2, 3])
def test_vtu_read_back_by_meshio_holds_the_snapshot_values(tmp_path, dim):
    snapshot = random_snapshot(257, dim)
    path = write_vtu(tmp_path / "snap.vtu", snapshot)
    assert_vtu_holds(path, snapshot)
    assert list(tmp_path.iterdir()) == [path]  # the temporary file was renamed away


def pvd_entries(path) -> list[tuple[float, str]]:
    root = ET.parse(path).getroot()
    assert root.attrib["type"] == "Collection"
    return [(float(d.attrib["timestep"]), d.attrib["file"]) for d in root.iter("DataSet")]


def test_run_with_vtk_writes_a_vtu_per_snapshot_and_a_pvd_time_series(tmp_path):
    scene = cases.get("dam-break-body", dim=2, dx=0.018)
    twinsph.simulate(scene, out=tmp_path, vtk=True, **SHORT)
    record = (tmp_path / "run.json").read_text()
    assert '"paraview": "snapshots.pvd"' in record
    entries = pvd_entries(tmp_path / "snapshots.pvd")
    snaps = sorted((tmp_path / "snapshots").glob("snap_*.npz"))
    assert len(entries) == len(snaps) >= 3
    for (t, file), npz in zip(entries, snaps, strict=True):
        assert file == f"snapshots/{npz.stem}.vtu"
        with np.load(npz) as data:
            snapshot = {name: data[name] for name in data.files}
        assert t == float(snapshot["t"])
        assert (snapshot["kind"] == 2).any()  # the body's particles and ids are there
        assert_vtu_holds(tmp_path / file, snapshot)


def test_twinsph_vtk_converts_an_existing_run(tmp_path, capsys):
    scene = cases.get("hydrostatic", dim=2, dx=0.05)
    twinsph.simulate(scene, out=tmp_path, **SHORT)
    assert not list(tmp_path.rglob("*.vtu"))
    assert main(["vtk", str(tmp_path)]) == 0
    assert "snapshots.pvd" in capsys.readouterr().out
    entries = pvd_entries(tmp_path / "snapshots.pvd")
    assert len(entries) == len(list((tmp_path / "snapshots").glob("snap_*.npz")))
    with np.load(tmp_path / "snapshots" / "snap_00001.npz") as data:
        snapshot = {name: data[name] for name in data.files}
    assert_vtu_holds(tmp_path / entries[1][1], snapshot)


def test_twinsph_vtk_of_a_folder_without_a_run_is_an_input_error(tmp_path, capsys):
    assert main(["vtk", str(tmp_path)]) == 2
    assert "has no run.json" in capsys.readouterr().err


def test_a_new_run_without_vtk_removes_the_earlier_runs_paraview_files(tmp_path):
    out = tmp_path / "run"
    args = ["run", "hydrostatic", "--dx", "0.05", "--t-end", "0.01", "--out", str(out),
            "--no-progress"]
    assert main([*args, "--vtk"]) == 0
    assert (out / "snapshots.pvd").exists() and list(out.rglob("*.vtu"))
    assert main(args) == 0
    assert not (out / "snapshots.pvd").exists() and not list(out.rglob("*.vtu"))


def test_a_parallel_file_lists_its_pieces_and_their_arrays(tmp_path):
    """write_pvtu over two pieces of one snapshot (as two ranks write them): a
    PUnstructuredGrid naming each piece, relative to its folder, and each point array with
    the type and components the pieces hold; each piece reads back as its rows."""
    from twinsph.paraview import write_pvtu

    snapshot = random_snapshot(40, 3)
    snapshot["index"] = np.arange(40)
    halves = [{k: (v if np.ndim(v) == 0 else v[rows]) for k, v in snapshot.items()}
              for rows in (slice(0, 25), slice(25, 40))]
    pieces = [write_vtu(tmp_path / f"snap_00000_rank{r}.vtu", half)
              for r, half in enumerate(halves)]
    pvtu = write_pvtu(tmp_path / "snap_00000.pvtu", pieces, halves[0])
    root = ET.parse(pvtu).getroot()
    grid = root.find("PUnstructuredGrid")
    assert root.get("type") == "PUnstructuredGrid" and grid is not None
    assert [p.get("Source") for p in grid.findall("Piece")] == [p.name for p in pieces]
    arrays = {a.get("Name"): (a.get("type"), a.get("NumberOfComponents"))
              for a in grid.find("PPointData")}
    assert arrays == {"velocity": ("Float64", "3"), "pressure": ("Float64", "1"),
                      "density": ("Float64", "1"), "kind": ("Int8", "1"),
                      "body_id": ("Int32", "1"), "surface": ("Int8", "1"),
                      "index": ("Int64", "1")}
    assert grid.find("PPoints")[0].get("NumberOfComponents") == "3"
    for piece, half in zip(pieces, halves, strict=True):
        np.testing.assert_array_equal(meshio.read(piece).point_data["index"].ravel(),
                                      half["index"])
