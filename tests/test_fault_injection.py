"""Faults injected where files are written: a process SIGKILLed in the middle of writing a
checkpoint, a snapshot or run.json leaves the previous file whole (and a run.json that
`twinsph render` reads); a full disk is one line with exit code 4 and no temporary file."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from twinsph import cases
from twinsph.checkpoint import read_checkpoint
from twinsph.cli import main
from twinsph.geometry import count_particles
from twinsph.render import load_record

ROOT = Path(__file__).resolve().parent.parent
RUN = ["run", "dam-break", "--dx", "0.0365", "--no-progress"]

# Runs the CLI in a child process that SIGKILLs itself when it is about to rename the
# `count`-th temporary file of `target` into place: written and flushed, not yet renamed.
KILLER = textwrap.dedent("""
    import os, signal, sys
    import twinsph.atomic as atomic
    target, count = sys.argv[1], int(sys.argv[2])
    real_replace, seen = os.replace, []
    def replace(source, destination):
        if os.path.basename(str(destination)) == target:
            seen.append(source)
            if len(seen) == count:
                os.kill(os.getpid(), signal.SIGKILL)
        real_replace(source, destination)
    atomic.os.replace = replace
    from twinsph.cli import main
    sys.exit(main(sys.argv[3:]))
""")


def _run_killed(tmp_path: Path, target: str, count: int, arguments: list[str]):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", KILLER, target, str(count), *arguments],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def killed_runs(tmp_path_factory):
    """One child run killed while writing its 2nd checkpoint, one while writing its 3rd
    snapshot, one while rewriting run.json (its 3rd write): (process, folder) each."""
    runs = {}
    for target, count in (("checkpoint.npz", 2), ("snap_00002.npz", 1), ("run.json", 3)):
        out = tmp_path_factory.mktemp(target.replace(".", "-"))
        done = _run_killed(out, target, count,
                           [*RUN, "--t-end", "0.02", "--output-interval", "0.002",
                            "--checkpoint-interval", "0.004", "--out", str(out)])
        runs[target] = done, out
    return runs


def test_sigkill_while_writing_a_checkpoint_leaves_the_previous_one_whole(killed_runs):
    done, out = killed_runs["checkpoint.npz"]
    assert done.returncode == -signal.SIGKILL, done.stderr
    saved = read_checkpoint(out / "checkpoint.npz")  # the 1st one, whole and valid
    assert 0.004 <= saved["meta"]["t"] < 0.008
    assert list(out.glob("checkpoint.npz.*.tmp"))  # the 2nd, never renamed over it


def test_sigkill_while_writing_a_snapshot_leaves_the_run_readable(killed_runs):
    done, out = killed_runs["snap_00002.npz"]
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert not (out / "snapshots" / "snap_00002.npz").exists()
    record = load_record(out)  # what `twinsph render` reads
    assert record["status"] == "running"
    assert [s["file"] for s in record["snapshots"]] == ["snapshots/snap_00000.npz",
                                                        "snapshots/snap_00001.npz"]
    scene = cases.get("dam-break", 2, dx=0.0365)
    particles = sum(count_particles(scene, scene.resolve()).values())
    for snapshot in record["snapshots"]:
        with np.load(out / snapshot["file"]) as data:
            assert data["x"].shape == (particles, 2)


def test_sigkill_while_rewriting_run_json_leaves_the_previous_record(killed_runs):
    done, out = killed_runs["run.json"]
    assert done.returncode == -signal.SIGKILL, done.stderr
    record = json.loads((out / "run.json").read_text())  # the 2nd write, whole
    assert record["status"] == "running" and len(record["snapshots"]) == 1


def test_a_full_disk_is_one_line_exit_4_naming_the_file(tmp_path, capsys, monkeypatch):
    import twinsph.atomic

    real_fdopen = os.fdopen

    class FullDisk:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def fileno(self):
            return self.handle.fileno()

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            pass

    monkeypatch.setattr(twinsph.atomic.os, "fdopen",
                        lambda fd, mode: FullDisk(real_fdopen(fd, mode)))
    assert main([*RUN, "--t-end", "0.002", "--out", str(tmp_path)]) == 4
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0]
    assert str(tmp_path) in lines[0]
    assert not list(tmp_path.rglob("*.tmp"))  # each failed write removed its temporary file


def test_a_disk_that_fills_during_the_run_keeps_the_previous_files(tmp_path, capsys,
                                                                   monkeypatch):
    """Snapshots 0 and 1 written, then the disk is full: exit 4, and what was written stays."""
    import twinsph.atomic

    real = twinsph.atomic.atomic_write_bytes
    written = []

    def filling(path, data):
        if Path(path).name.startswith("snap_") and len(written) >= 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        if Path(path).name.startswith("snap_"):
            written.append(path)
        real(path, data)

    monkeypatch.setattr("twinsph.output.atomic_write_bytes", filling)
    assert main([*RUN, "--t-end", "0.01", "--output-interval", "0.002", "--out",
                 str(tmp_path)]) == 4
    assert "snap_00002.npz" in capsys.readouterr().err
    record = load_record(tmp_path)
    assert len(record["snapshots"]) == 2 and record["status"] == "running"
