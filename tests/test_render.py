"""Pictures and animations: frames in the poster's colours with the case and time in the
title, 3D slices, colour by a field, MP4 with a GIF fallback, `twinsph run --render`, and
the same frames whether the surface flags were stored by the run or computed afresh."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgb

import twinsph
from twinsph import animate, cases
from twinsph.cli import main
from twinsph.particles import BODY, FLUID, WALL
from twinsph.reference.surface import surface_of_positions
from twinsph.render import COLOURS, draw_snapshot, load_snapshot, render_run, scene_limits

DX = 0.02
RECORD = {"case": "test-scene", "parameters": {"dx": DX, "dim": 2, "h": 1.5 * DX,
                                               "kernel": "wendland", "periodic": []},
          "domain": [[-0.2, -0.2], [1.0, 1.0]]}


def synthetic_snapshot(dim: int = 2) -> dict:
    """A fluid box on a wall row with a small body beside it; surface flags included."""
    counts = (12, 8) if dim == 2 else (8, 6, 6)
    index = np.stack([a.ravel() for a in np.meshgrid(*[np.arange(c) for c in counts],
                                                      indexing="ij")], axis=1)
    fluid = (index + 0.5) * DX
    wall = np.zeros((20, dim))
    wall[:, 0] = np.arange(20) * DX
    wall[:, 1] = -DX
    body = np.full((6, dim), 0.1)
    body[:, 0] = 0.35 + np.arange(6) * 0.5 * DX
    x = np.concatenate([fluid, wall, body])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL),
                           np.full(len(body), BODY)]).astype(np.int8)
    n = len(x)
    snapshot = {"t": 0.125, "x": x, "v": np.ones((n, dim)), "rho": np.full(n, 1000.0),
                "p": np.linspace(0.0, 100.0, n), "kind": kind,
                "body_id": np.where(kind == BODY, 0, -1).astype(np.int32)}
    snapshot["surface"] = surface_of_positions(x, kind, DX, 1.5 * DX, "wendland",
                                               (np.full(dim, -0.2), np.full(dim, 1.0)))
    return snapshot


def pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def count_colour(image: np.ndarray, colour: str, tolerance: int = 12) -> int:
    target = np.array([round(255 * c) for c in to_rgb(colour)])
    return int((np.abs(image - target).max(axis=-1) <= tolerance).sum())


def test_frame_draws_the_poster_colours_and_titles_case_and_time():
    snapshot = synthetic_snapshot()
    record = dict(RECORD)
    fig = draw_snapshot(snapshot, record, snapshot["surface"], scene_limits(snapshot, DX))
    image = pixels(fig)
    for name in ("fluid", "surface", "wall", "body"):
        assert count_colour(image, COLOURS[name]) > 50, name
    title = fig.axes[0].get_title()
    assert "test-scene" in title and "2D" in title and "t = 0.125 s" in title


def test_colour_by_pressure_draws_a_colour_bar_and_no_surface_red():
    snapshot = synthetic_snapshot()
    fig = draw_snapshot(snapshot, RECORD, snapshot["surface"], scene_limits(snapshot, DX),
                        color_by="pressure", value_range=(0.0, 100.0))
    assert len(fig.axes) == 2 and "pressure" in fig.axes[1].get_ylabel()
    image = pixels(fig)
    assert count_colour(image, COLOURS["surface"]) == 0
    assert count_colour(image, COLOURS["wall"]) > 50


def test_bad_colour_field_or_view_is_refused_naming_it():
    snapshot = synthetic_snapshot()
    limits = scene_limits(snapshot, DX)
    with pytest.raises(ValueError, match="color_by='density'"):
        draw_snapshot(snapshot, RECORD, snapshot["surface"], limits, color_by="density")
    with pytest.raises(ValueError, match="view='top'"):
        draw_snapshot(snapshot, RECORD, snapshot["surface"], limits, view="top")


def test_3d_slice_draws_only_the_particles_of_the_middle_slab():
    snapshot = synthetic_snapshot(dim=3)
    record = {**RECORD, "parameters": {**RECORD["parameters"], "dim": 3}}
    limits = scene_limits(snapshot, DX)
    fig = draw_snapshot(snapshot, record, snapshot["surface"], limits)
    drawn = sum(len(c.get_offsets()) for c in fig.axes[0].collections)
    z_mid = 0.5 * (limits[0, 2] + limits[1, 2])
    expected = int((np.abs(snapshot["x"][:, 2] - z_mid) < 0.75 * DX).sum())
    assert 0 < drawn == expected < len(snapshot["x"])
    assert "slice z =" in fig.axes[0].get_title()
    perspective = draw_snapshot(snapshot, record, snapshot["surface"], limits,
                                view="perspective")
    assert sum(len(c.get_offsets()) for c in perspective.axes[0].collections) == len(
        snapshot["x"])


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same short dam break, once with surface flags in its snapshots, once without."""
    scene = cases.get("dam-break", dim=2, dx=0.02)
    runs = {}
    for surface in (True, False):
        out = tmp_path_factory.mktemp(f"surface-{surface}")
        twinsph.simulate(scene, backend="reference", t_end=0.04, out=out, progress=False,
                         output_interval=0.02, surface=surface, case="dam-break")
        runs[surface] = out
    return runs


def test_render_computes_missing_flags_and_draws_the_same_frames(two_runs):
    stored = render_run(two_runs[True], fmt=None)
    computed = render_run(two_runs[False], fmt=None)
    assert (stored.surface_source, computed.surface_source) == ("snapshots", "positions")
    assert stored.count == computed.count == 3
    assert "surface" not in load_snapshot(two_runs[False] / "snapshots" / "snap_00002.npz")
    from PIL import Image

    for a, b in zip(stored.frames, computed.frames, strict=True):
        assert np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b)))


def test_animation_is_an_mp4_with_every_frame(two_runs):
    import imageio_ffmpeg

    result = render_run(two_runs[True], fmt="mp4", fps=5)
    assert result.animation.suffix == ".mp4"
    reader = imageio_ffmpeg.read_frames(str(result.animation))
    meta = next(reader)
    assert meta["fps"] == 5
    assert sum(1 for _ in reader) == result.count


def test_animation_falls_back_to_gif_when_mp4_cannot_be_written(two_runs, monkeypatch):
    from PIL import Image

    def no_ffmpeg(*args, **kwargs):
        raise RuntimeError("no ffmpeg here")

    monkeypatch.setattr(animate, "write_mp4", no_ffmpeg)
    result = render_run(two_runs[True], fmt="auto")
    assert result.animation.suffix == ".gif"
    with Image.open(result.animation) as gif:
        assert gif.n_frames == result.count
    with pytest.raises(ValueError, match="format='mp4' could not be written"):
        animate.write_animation(result.frames, two_runs[True] / "again", fmt="mp4")


def test_twinsph_run_render_runs_then_draws_and_animates(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "hydrostatic", "--dx", "0.05", "--t-end", "0.01", "--out", str(out),
                 "--no-progress", "--render", "--format", "gif", "--color-by", "speed",
                 "--output-interval", "0.005"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "surface flags stored in the snapshots" in printed
    snapshots = list((out / "snapshots").glob("snap_*.npz"))
    assert len(list((out / "frames").glob("frame_*.png"))) == len(snapshots)
    assert (out / "animation.gif").exists()
    with np.load(snapshots[0]) as data:
        assert "surface" in data.files


def test_twinsph_render_of_a_folder_without_a_run_is_an_input_error(tmp_path, capsys):
    assert main(["render", str(tmp_path)]) == 2
    assert "has no run.json" in capsys.readouterr().err


def test_a_new_run_in_the_same_folder_removes_the_earlier_runs_pictures(tmp_path):
    out = tmp_path / "run"
    args = ["run", "hydrostatic", "--dx", "0.05", "--t-end", "0.01", "--out", str(out),
            "--no-progress", "--output-interval", "0.005"]
    assert main([*args, "--render", "--format", "gif"]) == 0
    assert (out / "animation.gif").exists() and list((out / "frames").glob("*.png"))
    assert main(args) == 0
    assert not (out / "animation.gif").exists() and not list((out / "frames").glob("*.png"))
