"""Files users open elsewhere (gauges.csv, file modes, run.json as the run goes, the last
snapshot of a stopped run), compile time kept apart, and the estimate before the work."""

from __future__ import annotations

import csv
import json
import os
import stat
import time
from dataclasses import fields

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.faults import SimulationFault
from twinsph.gauges import Gauges

DX = 0.0365


def _scene(**params):
    return cases.get("dam-break", dim=2, dx=DX, **params)


@pytest.fixture(scope="module")
def gauged_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("gauged")
    gauges = Gauges(pressure_points=[(0.05, 0.01), (0.1, 0.02, )], height_at=[0.05, 0.1])
    old = os.umask(0o022)
    try:
        twinsph.simulate(_scene(), backend="reference", t_end=0.01, progress=False, out=out,
                         gauges=gauges, checkpoint_interval=0.005, vtk=True)
    finally:
        os.umask(old)
    return out


def test_gauges_csv_has_one_header_field_per_column(gauged_run):
    with open(gauged_run / "gauges.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    header, data = rows[0], rows[1:]
    assert header == ["t [s]", "kinetic energy [J]", "particles lost", "p_0 [Pa]",
                      "p_1 [Pa]", "height_0 [m]", "height_1 [m]"]
    assert data and all(len(row) == len(header) for row in data)
    table = np.genfromtxt(gauged_run / "gauges.csv", delimiter=",", names=True)
    assert len(table.dtype.names) == len(header) and len(table) == len(data)
    assert np.all(np.diff(table[table.dtype.names[0]]) > 0)  # the time column is time


def test_run_json_says_where_each_gauge_samples(gauged_run):
    record = json.loads((gauged_run / "run.json").read_text())
    assert record["gauges"] == {"p_0 [Pa]": {"point": [0.05, 0.01]},
                                "p_1 [Pa]": {"point": [0.1, 0.02]},
                                "height_0 [m]": {"x": 0.05}, "height_1 [m]": {"x": 0.1}}


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o027, 0o640)])
def test_every_output_file_has_mode_0666_less_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        twinsph.simulate(_scene(), backend="reference", t_end=0.004, progress=False,
                         out=tmp_path, gauges=Gauges(height_at=[0.05]),
                         checkpoint_interval=0.002, vtk=True)
    finally:
        os.umask(old)
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    names = {p.name for p in files}
    assert {"run.json", "checkpoint.npz", "gauges.csv", "snapshots.pvd",
            "snap_00000.npz"} <= names
    wrong = {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files
             if stat.S_IMODE(p.stat().st_mode) != mode}
    assert not wrong, f"expected {oct(mode)}: {wrong}"


def test_run_json_is_written_at_the_start_and_at_each_snapshot(tmp_path, monkeypatch):
    """A run that dies without cleaning up (here: an error no handler takes) leaves a
    run.json listing the snapshots so far, which `twinsph render`'s reader accepts."""
    from twinsph.render import load_record

    real_step = twinsph.Simulation.step
    seen = {}

    def step(self):
        if self.t > 0.006:
            seen["record"] = json.loads((tmp_path / "run.json").read_text())
            raise RuntimeError("the machine went away")
        real_step(self)

    monkeypatch.setattr(twinsph.Simulation, "step", step)
    with pytest.raises(RuntimeError):
        twinsph.simulate(_scene(), backend="reference", t_end=0.01, progress=False,
                         out=tmp_path, output_interval=0.002)
    record = load_record(tmp_path)
    assert record["status"] == "running"
    assert len(record["snapshots"]) >= 3  # t = 0, 0.002, 0.004 (0.006)
    assert all((tmp_path / s["file"]).is_file() for s in record["snapshots"])


def test_a_run_stopped_by_a_fault_keeps_a_final_snapshot(tmp_path):
    scene = _scene(density_band=0.02)
    with pytest.raises(SimulationFault) as fault:
        twinsph.simulate(scene, backend="reference", t_end=2.0, progress=False, out=tmp_path,
                         output_interval=1.0)
    record = json.loads((tmp_path / "run.json").read_text())
    last = record["snapshots"][-1]
    assert record["status"] == "stopped" and record["stopped"]
    assert last["step"] == fault.value.step and last["step"] > 0
    assert last["stopped"] == record["stopped"]
    assert (tmp_path / last["file"]).is_file()


def test_a_run_stopped_by_ctrl_c_keeps_a_final_snapshot(tmp_path, monkeypatch):
    real_check = twinsph.Simulation._check

    def check(self):
        real_check(self)
        if self.steps == 7:
            raise KeyboardInterrupt

    monkeypatch.setattr(twinsph.Simulation, "_check", check)
    with pytest.raises(KeyboardInterrupt):
        twinsph.simulate(_scene(), backend="reference", t_end=1.0, progress=False,
                         out=tmp_path, output_interval=0.5)
    record = json.loads((tmp_path / "run.json").read_text())
    assert [s["step"] for s in record["snapshots"]] == [0, 7]
    with np.load(tmp_path / record["snapshots"][-1]["file"]) as snap:
        assert int(snap["step"]) == 7


def test_compile_time_is_reported_apart_from_the_stage_times(tmp_path, monkeypatch):
    """A stage whose first call takes 0.5 s longer (as Numba's compilation does): that 0.5 s
    is the compile time, and the stage's time holds only its typical calls."""
    from twinsph.reference.backend import ReferenceBackend

    real = ReferenceBackend.compute_force
    calls = []

    def compute_force(self):
        calls.append(1)
        if len(calls) == 1:
            time.sleep(0.5)
        real(self)

    monkeypatch.setattr(ReferenceBackend, "compute_force", compute_force)
    result = twinsph.simulate(_scene(), backend="reference", t_end=0.005, progress=False,
                              out=tmp_path)
    assert 0.5 <= result.compile_time < 1.5
    assert result.stage_times["compute_force"] < 0.25
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["compile_time_s"] == pytest.approx(result.compile_time)
    assert sum(record["stage_times_s"].values()) < record["wall_time_s"]


# ----------------------------------------------------------------- the estimate
@pytest.mark.parametrize(("name", "params"), [
    ("dam-break", {"dx": DX}),
    ("dam-break", {"dx": DX, "boundary": "dbc"}),
    ("water-entry", {"dx": 0.11 / 4}),
])
def test_estimate_counts_the_particles_the_scene_builds(name, params):
    scene = cases.get(name, dim=2, **params)
    estimate = twinsph.Simulation.estimate(scene, 0.1, backend="reference")
    sim = twinsph.Simulation(scene, backend="reference")
    counts = sim.particle_counts
    assert (estimate.wall, estimate.body) == (counts["wall"], counts["body"])
    assert counts["fluid"] <= estimate.fluid <= 1.2 * counts["fluid"]  # bodies displace some
    assert estimate.steps >= 0.1 / (sim.dt * 1.001) * 0.5
    assert 0 < estimate.seconds[0] < estimate.seconds[1]


@pytest.mark.parametrize("dim", [2, 3])
def test_reference_bytes_per_particle_is_what_the_backend_holds(dim):
    from twinsph.estimate import REFERENCE_BYTES_PER_PARTICLE

    sim = twinsph.Simulation(cases.get("dam-break", dim=dim, dx=DX), backend="reference")
    backend, seen, held = sim.backend, set(), 0
    for value in vars(backend).values():
        arrays = [value]
        if hasattr(value, "__dataclass_fields__"):
            arrays = [getattr(value, f.name) for f in fields(value)]
        elif isinstance(value, tuple | list):
            arrays = list(value)
        for array in arrays:
            if isinstance(array, np.ndarray) and id(array) not in seen:
                seen.add(id(array))
                held += array.nbytes
    per_particle = (held - 8 * len(backend.head)) / sim.particle_counts["total"]
    assert per_particle == pytest.approx(REFERENCE_BYTES_PER_PARTICLE[dim], rel=0.05)


def test_a_scene_too_large_for_the_host_is_refused_before_allocating(monkeypatch):
    def no_particles(*args, **kwargs):
        raise AssertionError("particles were built for a scene that cannot fit")

    monkeypatch.setattr("twinsph.driver.build_particles", no_particles)
    scene = cases.get("dam-break", dim=2, dx=1e-6)
    with pytest.raises(ValueError, match="too large for this machine"):
        twinsph.Simulation(scene, backend="reference")
    with pytest.raises(ValueError, match="too large for this machine"):
        twinsph.simulate(scene, backend="reference", t_end=0.01, progress=False)


def test_a_run_of_more_than_1e8_steps_is_refused_unless_asked_for(monkeypatch):
    from twinsph.estimate import estimate_run

    with pytest.raises(ValueError, match="allow_long=True"):
        twinsph.simulate(_scene(), backend="reference", t_end=1e6, progress=False)
    estimate = estimate_run(_scene(), 1e6, "reference")
    assert estimate.steps > 10**8
    # asked for (or bounded by max_steps), it runs
    result = twinsph.simulate(_scene(), backend="reference", t_end=1e6, progress=False,
                              allow_long=True, max_steps=2)
    assert result.steps == 2


def test_cli_dry_run_prints_the_estimate_and_writes_nothing(tmp_path, capsys):
    from twinsph.cli import main

    out = tmp_path / "never"
    assert main(["run", "dam-break", "--dx", str(DX), "--dry-run", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "estimate: ~242 particles (32 fluid, 210 wall, 0 body)" in printed
    assert "steps" in printed
    assert "dry run" in printed and not out.exists()


@pytest.mark.parametrize(("name", "dim", "params"), [
    ("dam-break", 2, {"dx": DX / 2}),
    ("dam-break", 3, {"dx": DX}),
    ("water-entry", 2, {"dx": 0.11 / 4}),
])
def test_gpu_estimate_is_the_device_bytes_the_gpu_backend_would_check(name, dim, params):
    """The device bytes of the estimate against gpu/layout.py's count for the particles
    actually built, as GpuBackend makes it (its fields, its cells), computed on the host."""
    from twinsph.estimate import estimate_run
    from twinsph.geometry import build_particles, default_domain
    from twinsph.gpu.layout import (
        boundary_rows,
        estimate_device_bytes,
        first_boundary_id,
        gather_mode,
        kind_masses,
        particle_fields,
    )
    from twinsph.grid import make_grid, n_cells
    from twinsph.plan import make_plan

    scene = cases.get(name, dim=dim, **params)
    p = scene.resolve()
    particles, _ = build_particles(scene, p)
    plan = make_plan(p, particles)
    lo, hi = default_domain(particles, p)
    cells = n_cells(make_grid(lo, hi, p.support, p.periodic, p.cells_per_support, p.skin))
    fields = particle_fields(dim, np.float32, plan.has_frames, plan.has_bodies, p.integrator,
                             p.shifting, p.density_method == "summation",
                             uniform_mass=kind_masses(particles) is not None,
                             frames_by_id=first_boundary_id(particles.kind) is not None,
                             table_skin=p.skin > 0)
    built = estimate_device_bytes(particles.n, len(boundary_rows(particles.kind)), cells,
                                  fields, gather_mode(particles.n))
    estimate = estimate_run(scene, 0.1, "gpu", "float32")
    assert estimate.device_bytes == pytest.approx(built, rel=0.05)
