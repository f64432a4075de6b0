"""The poster's pictures: every snapshot of a run drawn with matplotlib, then animated.

Colours (the poster's): inner fluid blue, free-surface fluid red, wall particles cyan, body
particles pink; or, with `color_by`, fluid coloured by pressure or speed on one colour
scale for the whole run. The title gives the case, the dimension and the simulated time.
2D scenes are drawn in the x-y plane with markers one particle spacing across. 3D scenes
are drawn as the slice through the middle of the scene across z (a slab 1.5 dx thick, the
x-y plane seen from +z), or as a perspective view with y up, the walls faint and drawn
behind the fluid and bodies (`view='perspective'`).

Surface flags come from the snapshots when the run stored them (`twinsph run --render`
runs its backend's find_surface stage at each snapshot); otherwise they are computed here
from the snapshot's positions with the reference stage (twinsph.reference.surface), which
uses only positions and kinds, so both give the same flags for the same positions. The
result says which was used.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .particles import BODY, FLUID, LOST, WALL

COLOURS = {"fluid": "#1f4fd6", "surface": "#e3201b", "wall": "#19c3d9", "body": "#ff6fb5"}
COLOR_BY = {"pressure": ("pressure [Pa]", "viridis"), "speed": ("speed [m/s]", "plasma")}
VIEWS = ("auto", "slice", "perspective")
SLAB_HALF_WIDTH = 0.75  # half the thickness of a 3D slice, in particle spacings


@dataclass
class RenderResult:
    """What `render_run` wrote: frame PNGs, the animation (or None), where the flags came
    from ('snapshots' or 'positions'), and the snapshots drawn."""

    frames: list[Path]
    animation: Path | None
    surface_source: str
    count: int


# ------------------------------------------------------------------ reading a run
def load_record(out: Path) -> dict:
    """`out`/run.json, with a clear error for a folder that is not a finished twinsph run."""
    path = Path(out) / "run.json"
    try:
        record = json.loads(path.read_text())
        record["snapshots"], record["parameters"]  # noqa: B018 (the keys must be there)
    except FileNotFoundError:
        raise ValueError(f"run folder {str(out)!r} is not valid: it has no run.json") from None
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{str(path)!r} is not valid: not a twinsph run record "
                         f"({type(error).__name__}: {error})") from None
    if not record["snapshots"]:
        raise ValueError(f"run folder {str(out)!r} is not valid: run.json lists no snapshots")
    return record


def load_snapshot(path: Path) -> dict:
    """A snapshot .npz as a dict of arrays (t and step as floats/ints)."""
    with np.load(path) as data:
        snapshot = {name: data[name] for name in data.files}
    snapshot["t"] = float(snapshot["t"])
    return snapshot


def surface_of_snapshot(snapshot: dict, record: dict) -> tuple[np.ndarray, str]:
    """(flags (N,) int8, source): the snapshot's own `surface` flags ('snapshots'), or flags
    computed from its positions with the reference find_surface stage ('positions')."""
    if "surface" in snapshot:
        return np.asarray(snapshot["surface"], np.int8), "snapshots"
    from .reference.surface import surface_of_positions

    params = record["parameters"]
    flags = surface_of_positions(snapshot["x"], snapshot["kind"], dx=params["dx"],
                                 h=params["h"], kernel=params["kernel"],
                                 domain=record["domain"],
                                 periodic=tuple(params.get("periodic") or ()))
    return flags, "positions"


# ------------------------------------------------------------------ one picture
def particle_colours(kind: np.ndarray, surface: np.ndarray) -> np.ndarray:
    """(N,) colour strings: inner fluid, surface fluid, wall, body (lost: none drawn)."""
    colours = np.full(len(kind), COLOURS["fluid"], dtype=object)
    colours[(kind == FLUID) & (surface == 1)] = COLOURS["surface"]
    colours[kind == WALL] = COLOURS["wall"]
    colours[kind == BODY] = COLOURS["body"]
    return colours


def field_values(snapshot: dict, color_by: str) -> np.ndarray:
    """(N,) pressure [Pa] or speed |v| [m/s] of each particle."""
    if color_by == "pressure":
        return np.asarray(snapshot["p"], dtype=np.float64)
    return np.linalg.norm(np.asarray(snapshot["v"], dtype=np.float64), axis=1)


def scene_limits(snapshot: dict, dx: float) -> np.ndarray:
    """(2, d) lower and upper corners drawn: the particles' box (lost left out) with a margin
    of 3 dx plus 5% of its size (kept for every frame of a run)."""
    x = np.asarray(snapshot["x"])[np.asarray(snapshot["kind"]) != LOST]
    lo, hi = x.min(axis=0), x.max(axis=0)
    margin = 3.0 * dx + 0.05 * (hi - lo)
    return np.stack([lo - margin, hi + margin])


def _slice(snapshot: dict, limits: np.ndarray, dx: float) -> np.ndarray:
    """The particles of the slab |z - z_mid| < 0.75 dx through the middle of the scene."""
    z_mid = 0.5 * (limits[0, 2] + limits[1, 2])
    return np.abs(np.asarray(snapshot["x"])[:, 2] - z_mid) < SLAB_HALF_WIDTH * dx


def marker_area(ax, fig, dx: float) -> float:
    """Scatter marker area [pt^2] for a marker one particle spacing dx across (after the
    figure's layout is final)."""
    fig.canvas.draw()
    origin, step = ax.transData.transform([[0.0, 0.0], [dx, 0.0]])
    points = (step[0] - origin[0]) * 72.0 / fig.dpi
    return max(0.5, points) ** 2


def perspective_marker_area(fig, limits: np.ndarray, dx: float) -> float:
    """Marker area [pt^2] of a perspective view: dx as a share of the scene's largest extent,
    of about 0.7 of the figure's width (matplotlib 3D axes fill about that)."""
    share = dx / float((limits[1] - limits[0]).max())
    return max(0.5, share * 0.7 * fig.get_figwidth() * 72.0) ** 2


def figure_size(limits: np.ndarray, perspective: bool = False,
                colour_bar: bool = False) -> tuple[float, float]:
    """Figure size [in] that fits the x-y extent of `limits` into about 8 x 6 inches, with
    room for the title, the axis labels and a colour bar."""
    if perspective:
        return (8.0, 6.0)
    width, height = limits[1, :2] - limits[0, :2]
    aspect = float(height / width)
    plot_w, plot_h = (6.8, 6.8 * aspect) if aspect < 5.0 / 6.8 else (5.0 / aspect, 5.0)
    extra_w = 1.3 if colour_bar else 0.0
    return (max(3.5, plot_w + 1.0 + extra_w), max(2.5, plot_h + 1.0))


def draw_snapshot(snapshot: dict, record: dict, surface: np.ndarray, limits: np.ndarray,
                  color_by: str | None = None, value_range: tuple[float, float] | None = None,
                  view: str = "auto", size: tuple[float, float] | None = None,
                  dpi: int = 100):
    """One snapshot as a matplotlib Figure (Agg, not shown). `limits` (2, d) the corners
    drawn [m]; with `color_by` ('pressure' or 'speed') the fluid takes the colour scale
    `value_range`; `view` 'slice' or 'perspective' for 3D ('auto': slice); `size` in
    inches (default: from the scene's shape, `figure_size`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if color_by is not None and color_by not in COLOR_BY:
        raise ValueError(f"color_by={color_by!r} is not valid: expected one of "
                         f"{list(COLOR_BY)} or None")
    if view not in VIEWS:
        raise ValueError(f"view={view!r} is not valid: expected one of {list(VIEWS)}")
    params = record["parameters"]
    dx, dim = float(params["dx"]), int(params["dim"])
    kind = np.asarray(snapshot["kind"])
    x = np.asarray(snapshot["x"])
    shown = kind != LOST
    perspective = dim == 3 and view == "perspective"
    title = f"{record.get('case') or 'scene'}, {dim}D, t = {snapshot['t']:.3f} s"
    if dim == 3 and not perspective:
        shown &= _slice(snapshot, limits, dx)
        title += f" (slice z = {0.5 * (limits[0, 2] + limits[1, 2]):.3g} m)"
    colours = particle_colours(kind, surface)
    fig = Figure(figsize=size or figure_size(limits, perspective, color_by is not None),
                 dpi=dpi)
    FigureCanvasAgg(fig)
    # the perspective draws the scene's (x, z, y) as matplotlib's (X, Y, Z): y stays up
    drawn_axes = (0, 2, 1) if perspective else (0, 1)
    if perspective:
        ax = fig.add_subplot(projection="3d", proj_type="persp")
        ax.set_box_aspect(tuple(limits[1, list(drawn_axes)] - limits[0, list(drawn_axes)]),
                          zoom=1.2)
        ax.view_init(elev=24, azim=-58)
        ax.computed_zorder = False  # the faint walls behind everything, in drawing order
        ax.set_axis_off()
        for name, k in zip("xyz", drawn_axes, strict=True):
            getattr(ax, f"set_{name}lim")(limits[0, k], limits[1, k])
    else:
        ax = fig.add_subplot()
        ax.set_aspect("equal")
        ax.set_xlim(limits[0, 0], limits[1, 0])
        ax.set_ylim(limits[0, 1], limits[1, 1])
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    drawn = []

    def scatter(mask, colour, alpha=1.0, values=None):
        if not mask.any():
            return None
        coords = [x[mask, k] for k in drawn_axes]
        shade = {"depthshade": False} if perspective else {}
        if values is None:
            drawn.append(ax.scatter(*coords, s=4.0, c=list(colour[mask]), linewidths=0,
                                    alpha=alpha, **shade))
        else:
            drawn.append(ax.scatter(*coords, s=4.0, c=values[mask],
                                    cmap=COLOR_BY[color_by][1], vmin=value_range[0],
                                    vmax=value_range[1], linewidths=0, **shade))
        return drawn[-1]

    scatter(shown & (kind == WALL), colours, alpha=0.15 if perspective else 1.0)
    scatter(shown & (kind == BODY), colours)
    fluid = shown & (kind == FLUID)
    legend = [("wall", COLOURS["wall"]), ("body", COLOURS["body"])]
    if color_by is None:
        scatter(fluid, colours)
        legend = [("fluid", COLOURS["fluid"]), ("free surface", COLOURS["surface"])] + legend
    else:
        mappable = scatter(fluid, colours, values=field_values(snapshot, color_by))
        if mappable is not None:
            fig.colorbar(mappable, ax=ax, label=COLOR_BY[color_by][0], fraction=0.05,
                         pad=0.02)
    present = {"wall": (kind == WALL).any(), "body": (kind == BODY).any()}
    handles = [Line2D([], [], marker="o", linestyle="", color=colour, label=label)
               for label, colour in legend if present.get(label, True)]
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize="small", framealpha=0.8)
    ax.set_title(title)
    fig.tight_layout()
    area = perspective_marker_area(fig, limits, dx) if perspective else marker_area(ax, fig, dx)
    for collection in drawn:
        collection.set_sizes([area])
    return fig


# ------------------------------------------------------------------ a whole run
def value_range_of(snapshots: list[dict], color_by: str) -> tuple[float, float]:
    """One colour scale for the run: the 1st and 99th percentiles of the fluid's values
    over all snapshots."""
    values = np.concatenate([field_values(s, color_by)[np.asarray(s["kind"]) == FLUID]
                             for s in snapshots])
    if values.size == 0:
        return 0.0, 1.0
    lo, hi = (float(v) for v in np.percentile(values, [1.0, 99.0]))
    return (lo, hi) if hi > lo else (lo - 0.5, lo + 0.5)


def render_run(out: Path, color_by: str | None = None, view: str = "auto",
               fmt: str | None = "auto", fps: float = 10.0, size=None,
               dpi: int = 100, frames_dir: Path | None = None) -> RenderResult:
    """Draw every snapshot of the run in `out` to `frames_dir` (default `out`/frames,
    emptied first) as frame_NNNNN.png, then animate them into `out`/animation.mp4 (or
    .gif; twinsph.animate) unless fmt is None."""
    from .animate import FORMATS, write_animation

    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"format={fmt!r} is not valid: expected one of {list(FORMATS)}")
    if not (isinstance(dpi, int) and 10 <= dpi <= 1000):
        raise ValueError(f"dpi={dpi!r} is not valid: expected a whole number 10 .. 1000")
    out = Path(out)
    record = load_record(out)
    snapshots = [load_snapshot(out / item["file"]) for item in record["snapshots"]]
    dx = float(record["parameters"]["dx"])
    limits = scene_limits(snapshots[0], dx)
    value_range = value_range_of(snapshots, color_by) if color_by is not None else None
    frames_dir = Path(frames_dir) if frames_dir is not None else out / "frames"
    if frames_dir.exists():
        shutil.rmtree(frames_dir)
    frames_dir.mkdir(parents=True)
    frames, sources = [], set()
    for index, snapshot in enumerate(snapshots):
        surface, source = surface_of_snapshot(snapshot, record)
        sources.add(source)
        fig = draw_snapshot(snapshot, record, surface, limits, color_by, value_range, view,
                            size, dpi)
        path = frames_dir / f"frame_{index:05d}.png"
        fig.savefig(path, dpi=dpi)
        frames.append(path)
    animation = None
    if fmt is not None:
        for stale in (out / "animation.mp4", out / "animation.gif"):
            stale.unlink(missing_ok=True)
        animation = write_animation(frames, out / "animation", fps=fps, fmt=fmt)
    source = sources.pop() if len(sources) == 1 else "snapshots and positions"
    return RenderResult(frames, animation, source, len(frames))
