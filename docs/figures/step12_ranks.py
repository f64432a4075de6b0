"""Step 12: the slabs and halos of a 2D dam break on 2 and 4 ranks, at the start (cut across
the column's height) and at t = 0.3 s (across the wave's length), chosen by the functions
the rank backend calls (twinsph/ranks/decomposition.py, halo.py), here on one process.

python docs/figures/step12_ranks.py   (writes step12_ranks.png)
"""

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph import Simulation, cases
from twinsph.particles import LOST
from twinsph.ranks import halo
from twinsph.ranks.decomposition import (
    balanced_slabs,
    columns_of,
    cut_axis,
    turned_axis,
    working_counts,
    working_extent,
)

A = 0.146  # column width a [m]
TIMES = (0.0, 0.3)  # [s]
RANKS = (2, 4)
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
sim = Simulation(cases.get("dam-break", dim=2, dx=A / 15), backend="reference")
grid = sim.backend.grid
axis = cut_axis(grid)
fig, axes = plt.subplots(len(RANKS), len(TIMES), figsize=(7.5, 7.5), layout="constrained",
                         sharex=True, sharey=True)
for j, t in enumerate(TIMES):
    sim.run(t, progress=False)
    pt = sim.backend.particles
    axis = turned_axis(*working_extent(pt.x, pt.kind), axis)
    column = columns_of(pt.x, grid, axis)
    listed = pt.kind != LOST
    for i, ranks in enumerate(RANKS):
        ax = axes[i, j]
        counts = working_counts(column, pt.kind, grid.shape[axis])
        slabs = balanced_slabs(counts, ranks, axis, bool(grid.periodic[axis]))
        owner = slabs.owner_of(column)
        for r in range(ranks):
            mine = owner == r
            ax.scatter(*pt.x[mine].T, s=2, color=COLOURS[r], label=f"rank {r}")
        # rank 0's halo: the rows each other rank s sends it
        rows = []
        for s in range(1, ranks):
            held = np.flatnonzero(owner == s)
            sent = halo.rows_to(slabs, column[held], listed[held], grid.reach, s)[0]
            rows.append(held[sent])
        rows = np.concatenate(rows)
        ax.scatter(*pt.x[rows].T, s=9, facecolors="none", edgecolors="k", linewidths=0.4,
                   label="rank 0's halo")
        for b in slabs.bounds[1:-1]:
            cut = (ax.axhline, ax.axvline)[1 - axis]
            cut(grid.lo[axis] + b * grid.cell_size[axis], color="0.3", lw=0.6, ls="--")
        ax.set(aspect="equal", title=f"{ranks} ranks, t = {sim.t:.2f} s")
axes[0, 0].legend(loc="upper right", fontsize=7, markerscale=2)
for ax in axes[-1]:
    ax.set_xlabel("x [m]")
for ax in axes[:, 0]:
    ax.set_ylabel("y [m]")
finish(fig, "step12_ranks")
