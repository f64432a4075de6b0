"""Step 2: one small scene's cells, the reference's linked lists, the GPU's sorted arrays,
and the pair checks of the cell table against brute force.

python docs/figures/step02_neighbours.py   (writes step02_neighbours.png)
"""

import time

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph.reference.table import (
    brute_force_pairs,
    build_table,
    count_candidates,
    make_grid,
    n_cells,
    table_pairs,
)


def table_of(x, support, lo, hi):
    """The reference's table (grid, head, next_in_cell, cell_of) of positions x."""
    grid = make_grid(lo, hi, support)
    n = len(x)
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell = np.full(n, -1, np.int64)
    cell_of = np.full(n, -1, np.int64)
    build_table(x, np.zeros(n, np.int8), grid, head, next_in_cell, cell_of)
    return grid, head, next_in_cell, cell_of


# ---------------------------------------------------------------- a scene of 20 particles
rng = np.random.default_rng(7)
x = rng.uniform((0.05, 0.05), (3.95, 2.95), size=(20, 2))
grid, head, next_in_cell, cell_of = table_of(x, 1.0, (0.0, 0.0), (4.0, 3.0))
# the GPU's arrays, computed here with NumPy as gpu/table.cu computes them
n = len(x)
sort_key = cell_of * n + np.arange(n)
order = np.argsort(sort_key, kind="stable")
sorted_cell = cell_of[order]
cell_start = np.full(n_cells(grid), -1)
cell_end = np.full(n_cells(grid), -1)
for i, c in enumerate(sorted_cell):
    if i == 0 or sorted_cell[i - 1] != c:
        cell_start[c] = i
    if i == n - 1 or sorted_cell[i + 1] != c:
        cell_end[c] = i + 1

fig = plt.figure(figsize=(10, 6.0))
ax = fig.add_axes([0.04, 0.40, 0.44, 0.56])
nx, ny = grid.shape
for cx in range(nx):
    for cy in range(ny):
        h = cx * ny + cy
        ax.add_patch(plt.Rectangle((cx, cy), 1, 1, fill=False, lw=0.8, color="0.6"))
        ax.text(cx + 0.04, cy + 0.9, f"cell {h}", fontsize=7, color="0.4", va="top")
for c in range(n_cells(grid)):  # each cell's list: head[c] -> next_in_cell -> ... -> -1
    a = head[c]
    while a >= 0 and next_in_cell[a] >= 0:
        b = next_in_cell[a]
        ax.annotate("", xy=x[b], xytext=x[a],
                    arrowprops=dict(arrowstyle="->", color="C1", lw=1.2, shrinkA=6, shrinkB=6))
        a = b
ax.plot(*x.T, "o", color="C0", ms=11, zorder=3)
for i, p in enumerate(x):
    ax.text(*p, str(i), color="white", ha="center", va="center", fontsize=7, zorder=4)
centre = x[5]
ax.add_patch(plt.Circle(centre, 1.0, fill=False, ls="--", color="C3"))
ax.set(xlim=(0, nx), ylim=(0, ny), aspect="equal", xticks=[], yticks=[],
       title="cells of edge 2h, linked lists (arrows), support of 5 (dashed)")

rows = [("cell_of[i]", cell_of), ("next_in_cell[i]", next_in_cell)]
text = [f"reference (index i = 0..{n - 1}):"]
text += [f"  {name:<16}" + " ".join(f"{v:2d}" for v in arr) for name, arr in rows]
text += [f"  {'head[cell]':<16}" + " ".join(f"{v:2d}" for v in head), "",
         f"GPU (sorted position s = 0..{n - 1}):",
         f"  {'original_id[s]':<16}" + " ".join(f"{v:2d}" for v in order),
         f"  {'cell_of[s]':<16}" + " ".join(f"{v:2d}" for v in sorted_cell),
         f"  {'cell_start[cell]':<16}" + " ".join(f"{v:2d}" for v in cell_start),
         f"  {'cell_end[cell]':<16}" + " ".join(f"{v:2d}" for v in cell_end)]
fig.text(0.04, 0.06, "\n".join(text), family="monospace", fontsize=7.5, va="bottom")

# ---------------------------------------------------------------- O(N) against O(N^2)
ax2 = fig.add_axes([0.57, 0.40, 0.40, 0.53])
sizes, candidates, t_table, t_brute, brute_sizes = [], [], [], [], []
dx = 0.01
support = 3.0 * dx  # 2h with h = 1.5 dx
for side in (10, 20, 40, 80, 160):
    g = (np.arange(side) + 0.5) * dx
    pos = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    pos += rng.normal(0.0, 0.05 * dx, pos.shape)
    lo, hi = (-dx, -dx), (side * dx + dx, side * dx + dx)
    grid_n, head_n, next_n, cell_n = table_of(pos, support, lo, hi)
    sizes.append(len(pos))
    candidates.append(count_candidates(pos, grid_n, head_n, next_n, cell_n).sum())
    table_pairs(pos, grid_n, head_n, next_n, cell_n)  # compiled before timing
    start = time.perf_counter()
    found = table_pairs(pos, grid_n, head_n, next_n, cell_n)
    t_table.append(time.perf_counter() - start)
    if len(pos) <= 6400:
        active = np.ones(len(pos), np.bool_)
        brute_force_pairs(pos[:10], active[:10], grid_n.periodic, grid_n.box_length, support)
        start = time.perf_counter()
        brute = brute_force_pairs(pos, active, grid_n.periodic, grid_n.box_length, support)
        t_brute.append(time.perf_counter() - start)
        brute_sizes.append(len(pos))
        assert len(brute) == len(found)
sizes = np.array(sizes)
ax2.loglog(sizes, candidates, "o-", label="pair checks, cell table (counted)")
ax2.loglog(sizes, sizes * (sizes - 1), "s-", label="pair checks, brute force N(N-1)")
ax2.set(xlabel="particles N", ylabel="pair checks per pass")
ax3 = ax2.twinx()
ax3.loglog(sizes, t_table, "o:", color="C2", label="time, cell table")
ax3.loglog(brute_sizes, t_brute, "s:", color="C3", label="time, brute force")
ax3.set_ylabel("wall time of one pass [s] (this machine)")
lines = ax2.get_legend_handles_labels()
lines3 = ax3.get_legend_handles_labels()
ax2.legend(lines[0] + lines3[0], lines[1] + lines3[1], fontsize=7, loc="upper left")
ax2.set_title(f"{candidates[-1] / sizes[-1]:.0f} checks per particle, whatever N")
finish(fig, "step02_neighbours")
