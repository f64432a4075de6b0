"""Experimental and reference data shipped with twinsph (twinsph/data/*.csv).

Each file starts with '#' lines giving its source, geometry and nondimensionalisation,
copied with the numbers from the project's validation data set; then a header row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data"


def available() -> list[str]:
    return sorted(p.stem for p in DATA.glob("*.csv"))


def load(name: str) -> np.ndarray:
    """The table `name` (file stem) as a structured array with the header's column names."""
    path = DATA / f"{name}.csv"
    if not path.is_file():
        raise ValueError(f"data set {name!r} is not valid: expected one of {available()}")
    with path.open() as handle:
        lines = [line for line in handle if not line.startswith("#")]
    return np.genfromtxt(lines, delimiter=",", names=True)


def source(name: str) -> str:
    """The '#' header of data set `name`: where the numbers come from."""
    with (DATA / f"{name}.csv").open() as handle:
        return "".join(line[2:] for line in handle if line.startswith("#"))
