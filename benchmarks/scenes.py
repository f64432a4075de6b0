"""The scenes the benchmarks time: the shipped dam break at a chosen number of particles.

Sizes are targets for the fluid particles (the column a x 2a [x a] holds 2 (a/dx)^d of
them); the tank's wall particles come on top, so the total N that every result reports is
larger, most of all at small sizes (walls grow as N^((d-1)/d)).
"""

from __future__ import annotations

from twinsph import cases

from .reference_speed import dam_break_dx


def dam_break(target_fluid: float, dim: int, h_over_dx: float | None = None):
    """The dam-break scene (twinsph.cases, Martin & Moyce n^2 = 2) with about
    `target_fluid` fluid particles; `h_over_dx` overrides the kernel's default 1.5."""
    extra = {} if h_over_dx is None else {"h_over_dx": h_over_dx}
    return cases.get("dam-break", dim, dx=dam_break_dx(target_fluid, dim), **extra)


def dam_break_body(target_fluid: float, dim: int):
    """The dam break with the movable box on the floor (the scene that runs move_body)."""
    return cases.get("dam-break-body", dim, dx=dam_break_dx(target_fluid, dim))


def parse_size(text: str) -> float:
    """'1e6' or '3e5' -> a particle count target; raises naming the value."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"size={text!r} is not valid: expected a number such as 1e5") from None
    if not value >= 10:
        raise ValueError(f"size={text!r} is not valid: expected at least 10 particles")
    return value
