"""The slabs: the domain cut across its longest axis into one slab of cell columns per rank.

A slab is a run of whole cell columns of the neighbour table's grid (twinsph/grid.py) along
the cut axis, so that a rank's cells are the serial run's cells and the stencil of a cell
reaches a known number of columns (`Grid.reach`) into the neighbouring slabs. The cuts are
placed where the running count of working particles (fluid and body: the ones the pair
stages do work for) crosses k/R of the total, k = 1..R-1, from the counts per column summed
over every rank. At every table rebuild they are chosen again, so that they follow the flow,
and so is the axis: the first slabs cut the domain's longest axis, later ones the longest
axis of the working particles' extent (`turned_axis`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grid import Grid
from ..particles import BODY, FLUID


@dataclass(frozen=True)
class Slabs:
    """R slabs of cell columns along `axis`: rank r owns columns bounds[r]..bounds[r+1]-1."""

    axis: int
    bounds: np.ndarray  # (R + 1,) int64 column bounds, bounds[0] = 0, bounds[R] = columns
    columns: int  # cells along the axis
    periodic: bool  # the axis wraps round (its first column neighbours its last)

    @property
    def ranks(self) -> int:
        return len(self.bounds) - 1

    def owner_of(self, column: np.ndarray) -> np.ndarray:
        """(N,) the rank owning each column (N,) (columns in 0..columns-1)."""
        return np.searchsorted(self.bounds, column, side="right") - 1

    def near(self, column: np.ndarray, rank: int, reach: int) -> np.ndarray:
        """(N,) bool: the column lies outside rank's slab and at most `reach` columns from
        it (wrapped round on a periodic axis): its particles are rank's halo."""
        first, last = int(self.bounds[rank]), int(self.bounds[rank + 1]) - 1
        if last < first:  # an empty slab needs no halo
            return np.zeros(column.shape, bool)
        below, above = first - column, column - last
        if self.periodic:
            below %= self.columns
            above %= self.columns
        inside = (column >= first) & (column <= last)
        return ~inside & (((below >= 1) & (below <= reach)) | ((above >= 1) & (above <= reach)))

    def as_dict(self, counts: np.ndarray, halos: np.ndarray, cell_size: float,
                lo: float) -> dict:
        """The decomposition for run.json: axis, cut positions [m], rows per rank."""
        return {"axis": self.axis, "ranks": self.ranks, "column_bounds": self.bounds.tolist(),
                "cuts_m": [lo + float(b) * cell_size for b in self.bounds[1:-1]],
                "owned_particles": counts.tolist(), "halo_particles": halos.tolist(),
                "cuts_chosen": "at every table rebuild, balancing fluid and body particles"}


#: How much longer another axis of the working particles' extent must be before the cuts
#: turn to it (so that two near-equal extents do not swap the slabs at every rebuild).
TURN_RATIO = 1.25


def cut_axis(grid: Grid) -> int:
    """The longest axis of the domain (the first of equals): the first slabs' axis."""
    return int(np.argmax(grid.box_length))


def working_extent(x: np.ndarray, kind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo (d,), hi (d,)) of the fluid and body particles' positions x (N, d) here; +inf
    and -inf where there are none (so that a minimum and a maximum over ranks ignore it)."""
    working = (((kind == FLUID) | (kind == BODY)) & np.isfinite(x).all(axis=1))[:, None]
    return (np.min(x, axis=0, where=working, initial=np.inf),
            np.max(x, axis=0, where=working, initial=-np.inf))


def turned_axis(lo: np.ndarray, hi: np.ndarray, axis: int) -> int:
    """The axis to cut across: the longest of the working particles' extent hi - lo (over
    every rank), where it is TURN_RATIO times the current axis's, else the current one. A
    dam break's column is cut across its height, the wave after the collapse along the
    floor."""
    extent = np.where(hi >= lo, hi - lo, 0.0)
    longest = int(np.argmax(extent))
    return longest if extent[longest] > TURN_RATIO * extent[axis] else axis


def columns_of(x: np.ndarray, grid: Grid, axis: int) -> np.ndarray:
    """(N,) the cell column of each position x (N, d) along `axis`, clipped into the grid
    (a particle outside it stays with the rank it is on: `RankBackend`)."""
    s = np.floor((x[:, axis] - grid.lo[axis]) / grid.cell_size[axis])
    s = np.where(np.isfinite(s), s, 0)
    return np.clip(s, 0, grid.shape[axis] - 1).astype(np.int64)


def working_counts(column: np.ndarray, kind: np.ndarray, columns: int) -> np.ndarray:
    """(columns,) fluid and body particles per column (this rank's rows)."""
    working = (kind == FLUID) | (kind == BODY)
    return np.bincount(column[working], minlength=columns).astype(np.int64)


def balanced_slabs(counts: np.ndarray, ranks: int, axis: int, periodic: bool) -> Slabs:
    """Slabs whose working-particle counts are as even as whole columns allow: cut k at the
    first column boundary where the running count reaches k/R of the total."""
    running = np.cumsum(counts)
    total = int(running[-1]) if running.size else 0
    targets = (np.arange(1, ranks) * total + ranks - 1) // ranks  # ceil(k total / R)
    inner = np.searchsorted(running, targets, side="left") + 1
    inner = np.clip(np.maximum.accumulate(inner), 0, len(counts))
    bounds = np.concatenate(([0], inner, [len(counts)])).astype(np.int64)
    return Slabs(axis, bounds, len(counts), periodic)
