"""Figures of the validation and the sweep: simulation against data at every resolution, the
convergence of the main error, and error against wall time with the Pareto front."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.errors import pareto_front  # noqa: E402


def _series_axes(vcase, records):
    names = []
    for rec in records:
        for name in rec.series:
            if name not in names and name != "lost":
                names.append(name)
    return names


def plot_validation(vcase, records, path: Path, title: str) -> Path:
    """Simulated series at all resolutions with the data, and the main error against dx."""
    ok = [r for r in records if r.series]
    if vcase.name == "hydrostatic":
        names = ["probes", "error"]
    else:
        names = _series_axes(vcase, ok)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.6 * (len(names) + 1), 4.0))
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, max(1, len(ok))))
    if vcase.name == "hydrostatic":
        _hydrostatic_axes(vcase, ok, axes[0], axes[1], colours)
    else:
        for ax, name in zip(axes[:-1], names, strict=True):
            for rec, colour in zip(ok, colours, strict=True):
                if name in rec.series:
                    s = rec.series[name]
                    ax.plot(s.t, s.y, color=colour, lw=1.2,
                            label=f"{vcase.length_label}/dx={rec.resolution}")
            if vcase.name == "taylor-green":
                t = np.linspace(0.0, vcase.t_end, 200)
                ax.plot(t, np.exp(-vcase.decay_rate_exact() * t), "k--", label="analytic")
                ax.set_yscale("log")
            beside = iter(("s", "^", "v", "D"))
            scored = iter(("o", "P", "X", "*"))
            for ref in vcase.references:
                if ref.series != name:
                    continue
                t, y = ref.points()
                marker = next(scored) if ref.scored else next(beside)
                face = "k" if ref.scored else "none"
                ax.plot(t, y, marker, mfc=face, mec="k" if ref.scored else "C3", ms=4, ls="none",
                        label=ref.label + ("" if ref.scored else " (not scored)"))
            xlabel, ylabel = vcase.plot_labels.get(name, ("t", name))
            ax.set(xlabel=xlabel, ylabel=ylabel, title=name)
            ax.legend(fontsize=7)
    _convergence_axes(vcase, ok, axes[-1])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _hydrostatic_axes(vcase, records, ax_p, ax_e, colours):
    probes = vcase.probes()
    if records:
        finest = records[-1]
        for i, name in enumerate(probes):
            s = finest.series[name]
            ax_p.plot(s.t, s.y, color=f"C{i % 10}", lw=1.0, label=name)
            ax_p.axhline(1.0 - probes[name][1] / vcase.length, color=f"C{i % 10}", ls="--",
                         lw=0.8)
        ax_p.set(xlabel="t [s]", ylabel="p / (rho0 g H)",
                 title=f"probes at {vcase.length_label}/dx={finest.resolution} "
                 "(dashed: rho0 g (H - y))")
        ax_p.legend(fontsize=6, ncol=3)
    for rec, colour in zip(records, colours, strict=True):
        names = list(probes)
        exact = np.array([1.0 - probes[n][1] / vcase.length for n in names])
        table = np.array([rec.series[n].y for n in names])
        err = np.max(np.abs(table - exact[:, None]), axis=0)
        ax_e.plot(rec.series[names[0]].t, err, color=colour,
                  label=f"{vcase.length_label}/dx={rec.resolution}")
    ax_e.set(xlabel="t [s]", ylabel="max probe |p - rho0 g (H-y)| / (rho0 g H)", yscale="log",
             title="largest probe error")
    ax_e.legend(fontsize=7)


def _convergence_axes(vcase, records, ax):
    res = [r.resolution for r in records if r.metrics]
    err = [r.metrics.get(vcase.primary, math.nan) for r in records if r.metrics]
    if res:
        ax.loglog(res, err, "o-k")
        ax.set_xticks(res, [str(r) for r in res])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        for r, e in zip(res, err, strict=True):
            ax.annotate(f"{e:.3g}", (r, e), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    ax.set(xlabel=f"resolution {vcase.length_label}/dx", ylabel=vcase.primary,
           title="main error against resolution")
    ax.yaxis.label.set_fontsize(7)


def plot_pareto(points, path: Path, title: str, error_name: str) -> Path:
    """Error against wall time on log axes, each run labelled; the Pareto front joined."""
    wall = np.array([p["wall_time"] for p in points], float)
    err = np.array([p["error"] for p in points], float)
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    groups = sorted({p["group"] for p in points})
    for i, group in enumerate(groups):
        sel = [k for k, p in enumerate(points) if p["group"] == group]
        ax.scatter(wall[sel], err[sel], color=f"C{i % 10}", s=22, label=group, zorder=3)
    for k, p in enumerate(points):
        if np.isfinite(err[k]) and np.isfinite(wall[k]):
            ax.annotate(p["label"], (wall[k], err[k]), fontsize=6, xytext=(3, 2),
                        textcoords="offset points")
    front = pareto_front(wall, err)
    if len(front):
        ax.plot(wall[front], err[front], "k--", lw=1.0, label="Pareto front", zorder=2)
        ax.scatter(wall[front], err[front], facecolors="none", edgecolors="k", s=70, zorder=4)
    ax.set(xscale="log", yscale="log", xlabel="wall time [s]", ylabel=error_name, title=title)
    failed = [k for k in range(len(points)) if not np.isfinite(err[k]) and np.isfinite(wall[k])]
    if failed:  # runs stopped by a fault: crosses on the top edge at their wall time
        edge = matplotlib.transforms.blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(wall[failed], np.full(len(failed), 0.98), "rx", transform=edge,
                label="stopped on a fault (no error)", clip_on=False)
        for k in failed:
            ax.annotate(points[k]["label"], (wall[k], 0.98), xycoords=edge, fontsize=6,
                        color="r", xytext=(3, -8), textcoords="offset points")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
