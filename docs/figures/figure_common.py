"""What every figure script shares: the checkout on sys.path, and `finish`, which saves the
figure as NAME.png in the current folder when a script runs on its own (under Sphinx's plot
directive the directive saves it)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def finish(fig, name: str) -> None:
    """Save `fig` as NAME.png in the current folder, unless Sphinx is building."""
    if "sphinx" in sys.modules:
        return
    out = Path.cwd() / f"{name}.png"
    fig.savefig(out, dpi=150, bbox_inches="tight")
    print(f"wrote {out}")
