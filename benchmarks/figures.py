"""The benchmark figures (docs/figures/): scaling against N, and GPU over reference.

Drawn from the JSON records of benchmarks/scaling.py and benchmarks/speedup.py, so a figure
can be redrawn without rerunning anything:

    python -m benchmarks.scaling --plot-only benchmarks/results/scaling-*.json
    python -m benchmarks.speedup --plot-only benchmarks/results/speedup-*.json
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _machine(record: dict) -> str:
    if record.get("card"):
        return record["card"].replace("NVIDIA ", "")
    return f"{record.get('cpu', 'CPU')}, 1 thread"


def _guide(ax, n_lo: float, n_hi: float, anchor_n: float, anchor_t: float, power: int,
           label: str) -> None:
    """The line t = anchor_t (N / anchor_n)^power across [n_lo, n_hi]."""
    n = np.geomspace(n_lo, n_hi, 8)
    ax.plot(n, anchor_t * (n / anchor_n) ** power, color="0.6", lw=1,
            ls=":" if power == 2 else "--", label=label)


def plot_scaling(records: list[dict], path: str | Path) -> Path:
    """Seconds per step (left) and ns per particle-step (right) against N, log-log, with
    the cell list and brute-force pair searches of the reference and O(N), O(N^2) guides."""
    plt = _pyplot()
    fig, (ax, ax_per) = plt.subplots(1, 2, figsize=(13, 7.5))
    all_n: list[float] = []
    first_step, first_brute = None, None
    for record in records:
        rows = sorted(record["rows"], key=lambda r: r["n_particles"])
        n = np.array([r["n_particles"] for r in rows], float)
        # the reference on its CPU time where it was measured (a shared machine's wall
        # clock also holds other work); the GPU on CUDA events
        cpu = all("cpu_seconds_per_step" in r for r in rows)
        t = np.array([r["cpu_seconds_per_step" if cpu else "seconds_per_step"] for r in rows])
        precision = rows[0]["precision"]
        summary = record.get("summary", {})
        fit = (summary.get("fit_cpu_time") if cpu else None) or summary.get("fit", {})
        exponent = fit.get("exponent")
        label = (f"step, {record['backend']} {record['dim']}D {precision} "
                 f"({_machine(record)}{', CPU time' if cpu else ''})")
        if exponent is not None:
            label += f": N^{exponent:.2f}"
            fluid = summary.get("fit_fluid", {}).get("exponent")
            if fluid is not None:
                label += f" (N_fluid^{fluid:.2f})"
            if record["backend"] == "gpu":
                label += f" from N={record['summary']['fit_from_n']:.2g}"
        marker = "o" if record["backend"] == "gpu" else "s"
        line = ax.loglog(n, t, marker=marker, label=label)[0]
        ax_per.semilogx(n, 1e9 * t / n, marker=marker, color=line.get_color(),
                        label=f"{record['backend']} {record['dim']}D {precision}, per particle")
        if all("n_fluid" in r for r in rows):
            fluid = np.array([r["n_fluid"] for r in rows], float)
            ax_per.semilogx(n, 1e9 * t / fluid, marker=marker, ls="--", mfc="none",
                            color=line.get_color(),
                            label=f"{record['backend']} {record['dim']}D {precision}, "
                                  "per fluid particle")
        all_n += list(n)
        if first_step is None:
            first_step = (n[0], t[0])
        for search in ("cell_list", "brute_force"):
            pts = [(r["n_particles"], r[f"{search}_s"]) for r in
                   record.get("neighbour_search", []) if f"{search}_s" in r]
            if not pts:
                continue
            sn, st = (np.array(v, float) for v in zip(*pts, strict=True))
            name = "cell list (table + pairs)" if search == "cell_list" else "brute-force pairs"
            ax.loglog(sn, st, marker="^" if search == "brute_force" else "v",
                      ls="-." if search == "brute_force" else "-", lw=1,
                      label=f"pair search, {name}, {record['dim']}D")
            all_n += list(sn)
            if search == "brute_force" and first_brute is None:
                first_brute = (sn[0], st[0])
    if all_n:
        lo, hi = min(all_n), max(all_n)
        if first_step is not None:
            _guide(ax, lo, hi, *first_step, 1, "O(N)")
        anchor = first_brute or first_step
        if anchor is not None:
            _guide(ax, lo, min(hi, 100 * lo), *anchor, 2, "O(N^2)")
    ax.set_xlabel("particles N (fluid and walls)")
    ax.set_ylabel("seconds")
    ax.set_title("time per step (velocity Verlet, one force evaluation) and pair search",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1)
    ax_per.set_yscale("log")
    ax_per.set_xlabel("particles N (fluid and walls)")
    ax_per.set_ylabel("ns per particle-step")
    ax_per.set_title("cost per particle (flat = O(N))", fontsize=10)
    ax_per.grid(True, which="both", alpha=0.3)
    ax_per.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    fig.suptitle("twinsph dam break: scaling with N")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_speedup(record: dict, path: str | Path) -> Path:
    """ns per particle-step of each backend (left) and GPU over reference (right) vs N."""
    plt = _pyplot()
    fig, (ax, ax_up) = plt.subplots(1, 2, figsize=(12, 5))
    rows = record["rows"]
    for key in sorted({(r["backend"], r["precision"]) for r in rows}):
        sel = sorted((r for r in rows if (r["backend"], r["precision"]) == key),
                     key=lambda r: r["n_particles"])
        n = [r["n_particles"] for r in sel]
        ax.loglog(n, [r["ns_per_particle_step"] for r in sel], marker="o",
                  label=f"{key[0]} {key[1]}")
    for precision, ratios in record["speedup"].items():
        n = [p["n_particles"] for p in ratios]
        ax_up.loglog(n, [p["speedup"] for p in ratios], marker="o",
                     label=f"GPU {precision} / reference")
    # the poster's figure (issue 6): over 450x at 1e6 particles in 2D
    ax_up.axhline(450, color="0.6", ls=":", lw=1, label="poster: 450x")
    machine = f"{record.get('card')}, reference on one core of {record.get('cpu')}"
    ax.set_xlabel("particles N")
    ax.set_ylabel("ns per particle-step")
    ax.set_title(f"{record['dim']}D dam break, same machine")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax_up.set_xlabel("particles N")
    ax_up.set_ylabel("speed-up (reference time / GPU time)")
    ax_up.set_title("GPU over the serial reference")
    ax_up.grid(True, which="both", alpha=0.3)
    ax_up.legend(fontsize=8)
    fig.suptitle(machine, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
