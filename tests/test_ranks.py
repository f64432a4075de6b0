"""Domain decomposition over MPI (twinsph/ranks): several ranks step a scene as one does.

The decomposed runs are started with `mpiexec -n R` (the `mpi` extra: mpi4py and the mpich
wheel, whose mpiexec sits beside the Python) on tests/ranks_run.py, and compared with the
same steps on one process here. Without mpi4py or mpiexec these tests are skipped, saying
which is missing. The README's test command runs the 200-step dam break on 2 ranks and the
fault tests (about 10 s); the slow part of CI the rest: migration and a periodic cut, every
integrator and wall model on 2 and 4 ranks, bodies, the turn of the cuts, the command line.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import twinsph
from twinsph import cases
from twinsph.ranks.decomposition import balanced_slabs

RUN = Path(__file__).with_name("ranks_run.py")


def _mpiexec() -> str | None:
    beside = Path(sys.executable).parent / "mpiexec"
    return str(beside) if beside.exists() else shutil.which("mpiexec")


MPIEXEC = _mpiexec()
needs_mpi = pytest.mark.skipif(
    MPIEXEC is None or importlib.util.find_spec("mpi4py") is None,
    reason="needs mpi4py and mpiexec (pip install 'twinsph[mpi]'): "
    f"mpi4py {'found' if importlib.util.find_spec('mpi4py') else 'missing'}, "
    f"mpiexec {MPIEXEC or 'missing'}",
)


def _mpiexec_run(ranks: int, args: list[str], timeout: float = 600):
    return subprocess.run([MPIEXEC, "-n", str(ranks), sys.executable, *args],
                          capture_output=True, text=True, timeout=timeout)


def _one_process(case: str, steps: int, **values) -> dict:
    """The state and last rates after `steps` steps on one process (the 'parallel'
    backend, which equals the reference to the bit: tests/test_parallel.py)."""
    sim = twinsph.Simulation(cases.get(case, 2, **values), backend="parallel")
    for _ in range(steps):
        sim.step()
    particles, _ = sim.backend.state()
    return {"x": particles.x, "v": particles.v, "rho": particles.rho, "p": particles.p,
            "t": sim._clock, "domain": sim.domain, **sim.backend.derivatives()}


def _ranks(tmp_path, ranks: int, case: str, steps: int, **values) -> dict:
    out = tmp_path / f"ranks-{ranks}.npz"
    settings = [f"{k}={json.dumps(v)}" for k, v in values.items()]
    done = _mpiexec_run(ranks, [str(RUN), str(out), case, str(steps), *settings])
    assert done.returncode == 0, done.stderr[-3000:]
    saved = dict(np.load(out))
    saved["decomposition"] = json.loads(str(saved["decomposition"]))
    return saved


def _assert_same_run(one: dict, many: dict, ranks: int) -> None:
    size = float(np.max(one["domain"][1] - one["domain"][0]))
    far = float(np.abs(many["x"] - one["x"]).max())
    assert far <= 1e-8 * size, f"positions {far:.3g} m apart under {ranks} ranks"
    assert float(many["t"]) == float(one["t"]), "the ranks took other time steps"
    # every stage's output at the last step, from the same state: the same bits
    for name in ("rho", "p", "v", "drho", "acc", "visc_max"):
        assert np.array_equal(many[name], one[name]), f"{name} differs under {ranks} ranks"


@needs_mpi
@pytest.mark.slow  # ~30 s from an empty cache (each rank compiles): with the slow tests
def test_two_ranks_run_200_steps_of_the_dam_break_as_one_rank(tmp_path):
    values = {"integrator": "verlet-dualsphysics"}
    one = _one_process("dam-break", 200, **values)
    many = _ranks(tmp_path, 2, "dam-break", 200, **values)
    _assert_same_run(one, many, 2)
    assert many["decomposition"]["ranks"] == 2
    assert min(many["decomposition"]["halo_particles"]) > 0


@pytest.mark.slow
@needs_mpi
@pytest.mark.parametrize("ranks", [2, 4])
@pytest.mark.parametrize("values", [
    {"integrator": "verlet"},
    {"integrator": "predictor-corrector"},
    {"integrator": "verlet-dualsphysics", "boundary": "dbc"},
    {"integrator": "verlet", "boundary": "adami"},
    {"integrator": "verlet-dualsphysics", "table_skin": 0.2},
], ids=lambda v: "-".join(str(x) for x in v.values()))
def test_every_integrator_and_wall_model_runs_200_steps_on_several_ranks_as_on_one(
        tmp_path, ranks, values):
    one = _one_process("dam-break", 200, **values)
    _assert_same_run(one, _ranks(tmp_path, ranks, "dam-break", 200, **values), ranks)


@pytest.mark.slow
@needs_mpi
def test_particles_migrate_across_the_cuts_and_round_a_periodic_axis_as_on_one_rank(tmp_path):
    # the Taylor-Green vortices carry particles across the cut at x = 0.5 and across the
    # periodic faces, which join the two slabs a second time
    one = _one_process("taylor-green", 100)
    many = _ranks(tmp_path, 2, "taylor-green", 100)
    _assert_same_run(one, many, 2)
    assert many["decomposition"]["migrated_particles"] > 0, "no particle crossed a cut"


@pytest.mark.slow
@needs_mpi
def test_the_cuts_turn_from_the_column_to_the_wave_as_the_dam_breaks(tmp_path):
    # the column is cut across its height (y); once the wave is 1.25 times longer than the
    # water is deep, across its length (x): every row migrates, the results do not change
    one = _one_process("dam-break", 1600, dx=0.0146)
    many = _ranks(tmp_path, 2, "dam-break", 1600, dx=0.0146)
    _assert_same_run(one, many, 2)
    assert many["decomposition"]["axis"] == 0, many["decomposition"]


@pytest.mark.slow
@needs_mpi
def test_the_command_line_under_two_ranks_writes_one_record_with_the_decomposition(tmp_path):
    out = tmp_path / "run"
    args = ["-m", "twinsph", "run", "dam-break", "--backend", "reference", "--t-end", "0.01",
            "--out", str(out), "--no-progress"]
    done = _mpiexec_run(2, args, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count("done:") == 1, "a rank other than 0 printed its summary"
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "finished"
    assert record["decomposition"]["ranks"] == 2
    alone = tmp_path / "alone"
    subprocess.run([sys.executable, *args[:-3], "--out", str(alone), "--no-progress"], check=True,
                   capture_output=True, timeout=300)
    last = sorted((out / "snapshots").glob("snap_*.npz"))[-1]
    np.testing.assert_array_equal(np.load(last)["x"],
                                  np.load(alone / "snapshots" / last.name)["x"])


@pytest.mark.slow  # four runs, two of them on two ranks: ~2-3 min
@needs_mpi
def test_a_run_saved_on_two_ranks_restarts_on_two_or_on_one_as_if_never_stopped(tmp_path):
    """A dam break with a table skin checkpointed at 0.02 s by two ranks: restarted to 0.04 s
    on two ranks and on one process, both end where one process run straight through ends,
    to the bit (the checkpoint is gathered into the one-process form)."""
    base = ["-m", "twinsph", "run", "dam-break", "--backend", "parallel", "--no-progress",
            "--set", "table_skin=0.2", "--output-interval", "0.02"]
    saved = tmp_path / "saved"
    done = _mpiexec_run(2, [*base, "--t-end", "0.02", "--checkpoint-interval", "0.01",
                            "--out", str(saved)], timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    restart = [*base, "--restart", str(saved / "checkpoint.npz"), "--t-end", "0.04"]
    done = _mpiexec_run(2, [*restart, "--out", str(tmp_path / "on-two")], timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    for out, extra in (("on-one", ["--restart", str(saved / "checkpoint.npz")]),
                       ("straight", [])):
        args = [*base, *extra, "--t-end", "0.04", "--out", str(tmp_path / out)]
        subprocess.run([sys.executable, *args], check=True, capture_output=True, timeout=300)

    def last_snapshot(name):
        return np.load(sorted((tmp_path / name / "snapshots").glob("snap_*.npz"))[-1])

    straight = last_snapshot("straight")
    for name in ("on-two", "on-one"):
        restarted = last_snapshot(name)
        assert float(restarted["t"]) == float(straight["t"]), name
        for field in ("x", "v", "rho", "p"):
            assert np.array_equal(restarted[field], straight[field]), f"{field} ({name})"


@pytest.mark.slow  # two ranks compiling: ~40 s
@needs_mpi
def test_two_ranks_write_a_paraview_piece_each_and_rank_0_the_file_over_them(tmp_path):
    """--vtk on two ranks: every snapshot is a .pvtu over two .vtu pieces, listed in the
    .pvd; the pieces' particles, put in order by their `index`, are the gathered snapshot's."""
    meshio = pytest.importorskip("meshio")
    out = tmp_path / "run"
    done = _mpiexec_run(2, ["-m", "twinsph", "run", "dam-break", "--backend", "parallel",
                            "--t-end", "0.01", "--output-interval", "0.005", "--vtk",
                            "--out", str(out), "--no-progress"], timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    listed = [d.get("file") for d in ET.parse(out / "snapshots.pvd").getroot().iter("DataSet")]
    record = json.loads((out / "run.json").read_text())
    assert listed == [s["vtk"] for s in record["snapshots"]] and len(listed) >= 2
    for entry in record["snapshots"]:
        pieces = [out / "snapshots" / p.get("Source")
                  for p in ET.parse(out / entry["vtk"]).getroot().iter("Piece")]
        assert len(pieces) == 2
        read = [meshio.read(p) for p in pieces]
        index = np.concatenate([m.point_data["index"].ravel() for m in read])
        points = np.concatenate([m.points for m in read])
        gathered = np.load(out / entry["file"])
        assert np.array_equal(np.sort(index), np.arange(len(gathered["x"])))
        order = np.argsort(index)
        np.testing.assert_array_equal(points[order][:, :2], gathered["x"])


@needs_mpi
def test_a_fault_stops_every_rank_with_one_line_naming_the_rank_step_and_particle(tmp_path):
    done = _mpiexec_run(2, ["-m", "twinsph", "run", "dam-break", "--t-end", "0.01", "--out",
                            str(tmp_path / "run"), "--no-progress", "--set",
                            "density_band=0.002"], timeout=300)
    assert done.returncode == 3, done.stderr[-3000:]
    lines = [line for line in done.stderr.splitlines() if "simulation stopped" in line]
    assert len(lines) == 1, done.stderr
    assert "step 0" in lines[0] and "particle 0" in lines[0] and "on rank 0 of 2" in lines[0]


FAILING_RANK = """
import sys
from twinsph import cli
from twinsph.ranks.backend import RankBackend
from twinsph.ranks.world import world_rank

calls = []
advect = RankBackend.advect_stage

def advect_until_the_fifth(self, *args):
    calls.append(1)
    if world_rank() == 1 and len(calls) == 5:
        raise RuntimeError("injected failure")
    return advect(self, *args)

RankBackend.advect_stage = advect_until_the_fifth
sys.exit(cli.main(sys.argv[1:]))
"""


@needs_mpi
@pytest.mark.slow  # ~35 s of two ranks compiling: keeps the README's test command within 5 min
def test_an_exception_on_one_rank_stops_every_rank_naming_it(tmp_path):
    script = tmp_path / "fail.py"
    script.write_text(FAILING_RANK)
    done = _mpiexec_run(2, [str(script), "run", "dam-break", "--t-end", "0.01", "--out",
                            str(tmp_path / "run"), "--no-progress"], timeout=300)
    assert done.returncode != 0
    assert "rank 1 of 2 failed (RuntimeError: injected failure)" in done.stderr


@pytest.mark.slow
@needs_mpi
@pytest.mark.parametrize("ranks", [2, 4])
@pytest.mark.parametrize("case", ["water-entry", "dam-break-body"])
def test_a_body_moves_on_several_ranks_as_on_one(tmp_path, case, ranks):
    one = _one_process(case, 200)
    many = _ranks(tmp_path, ranks, case, 200)
    _assert_same_run(one, many, ranks)
    if case == "water-entry":  # the cylinder lies across a cut: its sums span the ranks
        assert sum(1 for n in many["decomposition"]["body_particles"] if n) > 1


def test_slabs_balance_the_working_particles_to_a_column():
    counts = np.array([0, 5, 5, 5, 5, 0, 20, 0])
    slabs = balanced_slabs(counts, 2, axis=0, periodic=False)
    halves = [counts[slabs.bounds[r]:slabs.bounds[r + 1]].sum() for r in range(2)]
    assert halves == [20, 20]
    assert slabs.owner_of(np.array([0, 4, 5, 7])).tolist() == [0, 0, 1, 1]


def test_a_halo_reaches_the_stencil_and_wraps_round_a_periodic_axis():
    slabs = balanced_slabs(np.ones(10, int), 2, axis=0, periodic=True)  # columns 0-4, 5-9
    column = np.arange(10)
    assert np.flatnonzero(slabs.near(column, 0, reach=1)).tolist() == [5, 9]
    assert np.flatnonzero(slabs.near(column, 1, reach=2)).tolist() == [0, 1, 3, 4]
    free = balanced_slabs(np.ones(10, int), 2, axis=0, periodic=False)
    assert np.flatnonzero(free.near(column, 0, reach=1)).tolist() == [5]
