"""ParaView output: one VTK unstructured grid (.vtu) per snapshot and a .pvd time series.

Each particle is a VTK vertex with point data `velocity` (3-vector [m/s]; z = 0 in 2D),
`pressure` [Pa], `density` [kg/m^3], `kind` (0 fluid, 1 wall, 2 body, 3 lost), `body_id`
(-1 off bodies) and, where the snapshot holds them, `surface` (1 on free-surface fluid,
twinsph.reference.surface). 2D positions get z = 0. Lost particles are kept (filter them
with a Threshold on `kind`), so particle i is point i in every file. Open the .pvd in
ParaView for the whole run; its time is the simulated time [s]. A run on several MPI ranks
writes each snapshot as one piece a rank (its own particles, with their scene `index`) and
a .pvtu over the pieces, which the .pvd lists.

Why pyevtk: it does one thing, write VTK XML files with raw binary appended data (compact
and fast to load), is pure Python on NumPy alone, and is kept up (1.7.0, 2026). meshio
reads and writes dozens of formats we do not need and has not had a release since 2024;
it serves here as the independent reader the tests check pyevtk's files with.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

#: The point data of a snapshot's .vtu: VTK name -> snapshot (.npz) field; `index`, the
#: particle's scene index, only in the pieces of a run on several ranks (whose pieces hold
#: other particles at each snapshot).
POINT_DATA = {"velocity": "v", "pressure": "p", "density": "rho", "kind": "kind",
              "body_id": "body_id", "surface": "surface", "index": "index"}


def _components(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, d) -> three contiguous float64 columns, z = 0 in 2D."""
    values = np.asarray(values, dtype=np.float64)
    columns = [np.ascontiguousarray(values[:, k]) for k in range(values.shape[1])]
    while len(columns) < 3:
        columns.append(np.zeros(len(values)))
    return tuple(columns)


def point_data(snapshot) -> dict:
    """The VTK point data of a snapshot (a mapping with the .npz fields)."""
    data = {}
    for name, field in POINT_DATA.items():
        if field not in snapshot:
            continue
        values = np.asarray(snapshot[field])
        if field == "v":
            data[name] = _components(values)
        elif field in ("kind", "surface"):
            data[name] = np.ascontiguousarray(values, dtype=np.int8)
        elif field == "body_id":
            data[name] = np.ascontiguousarray(values, dtype=np.int32)
        elif field == "index":
            data[name] = np.ascontiguousarray(values, dtype=np.int64)
        else:
            data[name] = np.ascontiguousarray(values, dtype=np.float64)
    return data


def write_vtu(path: Path, snapshot) -> Path:
    """Write `snapshot` (x (N, d), v, rho, p, kind, body_id, optional surface) to `path`
    (.vtu), atomically: pyevtk writes a temporary file that is renamed over it. The time
    goes in the .pvd (a VTK FieldData time would be lost on readers such as meshio)."""
    from pyevtk.hl import pointsToVTK

    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"path={str(path)!r} is not valid: expected a .vtu file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    x = np.asarray(snapshot["x"])
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise ValueError(f"x of shape {x.shape} is not valid: expected (N, 2) or (N, 3)")
    px, py, pz = _components(x)
    stem = path.parent / f".{path.stem}.{os.getpid()}.tmp"
    written = Path(pointsToVTK(str(stem), px, py, pz, data=point_data(snapshot)))
    os.replace(written, path)
    return path


def write_pvtu(path: Path, pieces: list[Path], sample) -> Path:
    """The parallel file (.pvtu) over the .vtu `pieces` of one snapshot (a rank's particles
    each), atomically; `sample` is a snapshot-like mapping with the pieces' fields, for the
    arrays' names, types and components. The piece names are relative to its folder."""
    from pyevtk.vtk import VtkParallelFile, VtkPUnstructuredGrid

    path = Path(path)
    if path.suffix != ".pvtu":
        raise ValueError(f"path={str(path)!r} is not valid: expected a .pvtu file name")
    stem = path.parent / f".{path.stem}.{os.getpid()}.tmp"
    parallel = VtkParallelFile(str(stem), VtkPUnstructuredGrid)
    parallel.openGrid()
    parallel.openData("PPoint")  # PPointData, as pyevtk's own parallel writers open it
    for name, values in point_data(sample).items():
        columns = values if isinstance(values, tuple) else (values,)
        parallel.addHeader(name, columns[0].dtype, len(columns))
    parallel.closeData("PPoint")
    parallel.openElement("PPoints")
    parallel.addHeader("points", np.dtype(np.float64), 3)
    parallel.closeElement("PPoints")
    for piece in pieces:
        parallel.addPiece(source=os.path.relpath(Path(piece), start=path.parent))
    parallel.closeGrid()
    parallel.save()
    os.replace(parallel.getFileName(), path)
    return path


def write_pvd(path: Path, entries: list[tuple[float, Path]]) -> Path:
    """The .pvd collection of (simulated time [s], .vtu path) entries, written atomically;
    the file names are stored relative to the .pvd's folder."""
    from .atomic import atomic_write_bytes

    path = Path(path)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for t, file in entries:
        relative = os.path.relpath(Path(file), start=path.parent).replace(os.sep, "/")
        lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" '
                     f'file="{relative}"/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    atomic_write_bytes(path, "\n".join(lines).encode())
    return path


def vtu_path_of(npz_path: Path) -> Path:
    """snapshots/snap_00003.npz -> snapshots/snap_00003.vtu."""
    return Path(npz_path).with_suffix(".vtu")


def convert_run(out: Path) -> tuple[Path, list[Path]]:
    """Write a .vtu beside each snapshot .npz that `out`/run.json lists, and
    `out`/snapshots.pvd; returns (pvd path, vtu paths). For `twinsph vtk OUT`."""
    out = Path(out)
    record_path = out / "run.json"
    try:
        record = json.loads(record_path.read_text())
        listed = record["snapshots"]
    except FileNotFoundError:
        raise ValueError(f"run folder {str(out)!r} is not valid: it has no run.json") from None
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{str(record_path)!r} is not valid: {error}") from None
    if not listed:
        raise ValueError(f"run folder {str(out)!r} is not valid: run.json lists no snapshots")
    entries, written = [], []
    for item in listed:
        npz = out / item["file"]
        with np.load(npz) as data:
            snapshot = {name: data[name] for name in data.files}
        vtu = write_vtu(vtu_path_of(npz), snapshot)
        entries.append((float(snapshot["t"]), vtu))
        written.append(vtu)
    return write_pvd(out / "snapshots.pvd", entries), written
