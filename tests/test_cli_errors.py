"""Command-line errors are one line with their documented exit code, never a traceback:
2 bad input, 4 an output that cannot be written (3 faults and 130 Ctrl-C: tests/test_cli.py)."""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

import pytest

from twinsph.cli import build_parser, main

RUN = ["run", "dam-break", "--dx", "0.0365", "--t-end", "0.002", "--no-progress"]
ROOT = Path(__file__).resolve().parent.parent


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twinsph: error: "), err
    return lines[0]


def _refuse_writes_under(folder: Path, monkeypatch, error: OSError) -> None:
    """Make every new file under `folder` fail as a read-only folder or filesystem does
    (root writes through chmod, so the refusal is injected where files are created)."""
    real = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kwargs):
        if dir is not None and Path(dir).resolve().is_relative_to(folder.resolve()):
            raise type(error)(error.errno, error.strerror, str(dir))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


def test_out_naming_an_existing_file_is_exit_4_naming_it(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("not a folder")
    assert main([*RUN, "--out", str(target)]) == 4
    line = _one_line(capsys)
    assert str(target) in line and "not a folder" in line
    assert target.read_text() == "not a folder"


def test_out_below_an_existing_file_is_exit_4(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert main([*RUN, "--out", str(target / "run")]) == 4
    assert str(target) in _one_line(capsys)


def test_out_in_a_read_only_folder_is_exit_4_naming_it(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if os.geteuid() == 0:
            _refuse_writes_under(folder, monkeypatch,
                                 PermissionError(errno.EACCES, "Permission denied"))
        assert main([*RUN, "--out", str(folder)]) == 4
    finally:
        folder.chmod(0o755)
    line = _one_line(capsys)
    assert str(folder) in line and "Permission denied" in line


def test_out_on_a_read_only_filesystem_is_exit_4(tmp_path, capsys, monkeypatch):
    _refuse_writes_under(tmp_path, monkeypatch,
                         OSError(errno.EROFS, "Read-only file system"))
    assert main([*RUN, "--out", str(tmp_path / "run")]) == 4
    line = _one_line(capsys)
    assert "Read-only file system" in line and str(tmp_path) in line


def test_an_output_error_during_the_run_is_exit_4(tmp_path, capsys, monkeypatch):
    """The folder was writable when the run began; a snapshot write fails later."""
    import twinsph.output

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "snapshots"))

    monkeypatch.setattr(twinsph.output.RunWriter, "write_snapshot", refuse)
    assert main([*RUN, "--out", str(tmp_path)]) == 4
    assert "snapshots" in _one_line(capsys)


@pytest.mark.parametrize(
    ("arguments", "words"),
    [
        (["--set", "periodic=0.5"], "periodic=0.5"),
        (["--set", "gravity=5"], "gravity"),
        (["--set", "rho0=1e-300"], "rho0"),
        (["--t-end", "nan"], "--t-end"),
        (["--t-end", "-1"], "--t-end"),
        (["--dx", "0"], "--dx"),
        (["--set", "cfl=2"], "cfl=2"),
        (["--set", "kernel=gauss"], "kernel='gauss'"),
        (["--dx", "0.000001"], "too large for this machine"),
        (["--t-end", "1e7"], "--allow-long"),
        (["--output-interval", "1e-9"], "output_interval=1e-09"),
    ],
)
def test_bad_values_exit_2_with_one_line(tmp_path, capsys, arguments, words):
    code = main([*RUN, "--out", str(tmp_path / "out"), *arguments])
    assert code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and words in err, err
    assert not (tmp_path / "out" / "run.json").exists()


def test_tiny_dx_is_refused_before_any_particle_is_built(tmp_path, capsys, monkeypatch):
    def no_particles(*args, **kwargs):
        raise AssertionError("particles were built for a scene that cannot fit")

    monkeypatch.setattr("twinsph.geometry.build_particles", no_particles)
    monkeypatch.setattr("twinsph.driver.build_particles", no_particles)
    assert main([*RUN, "--out", str(tmp_path), "--dx", "0.00001"]) == 2
    assert "too large for this machine" in _one_line(capsys)


def test_out_of_memory_anyway_is_exit_2_with_one_line(tmp_path, capsys, monkeypatch):
    def out_of_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr("twinsph.driver.simulate", out_of_memory)
    assert main([*RUN, "--out", str(tmp_path)]) == 2
    assert "out of memory" in _one_line(capsys)


def test_the_exit_codes_are_in_the_help_and_the_docs():
    from twinsph.cli import EXIT_CODES

    parser = build_parser()
    assert "4 an output that cannot be written" in EXIT_CODES
    assert "exit codes:" in parser.format_help()
    run_help = parser._subparsers._group_actions[0].choices["run"].format_help()
    assert "4 an output" in run_help.replace("\n", " ") and "--allow-long" in run_help
    docs = (ROOT / "docs" / "reference" / "cli.md").read_text()
    for code in ("0", "2", "3", "4", "130"):
        assert f"| {code} |" in docs


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda simulate, scene: simulate("dam-break", t_end=0.01), "scene='dam-break'"),
        (lambda simulate, scene: simulate(scene, t_end="0.01"), "t_end='0.01'"),
        (lambda simulate, scene: simulate(scene, t_end=0.01, max_steps=-5), "max_steps=-5"),
        (lambda simulate, scene: simulate(scene, t_end=0.01, checkpoint_interval=0.005),
         "without out="),
        (lambda simulate, scene: simulate(scene, t_end=0.01, sample_interval=0.001,
                                          output_interval=-1.0), "output_interval=-1.0"),
    ],
)
def test_simulate_refuses_bad_run_options_naming_them(call, words):
    from twinsph import cases, simulate

    scene = cases.get("dam-break", dim=2, dx=0.0365)
    with pytest.raises(ValueError) as error:
        call(simulate, scene)
    assert words in str(error.value)


def test_an_empty_scene_is_a_value_error_before_any_work():
    from twinsph import Scene, Simulation

    with pytest.raises(ValueError, match="no particles"):
        Simulation(Scene(2, 0.01, c0=10.0), backend="reference")
