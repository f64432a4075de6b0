"""Where Numba keeps the compiled stages: one cache folder per version of their sources.

Numba checks a cached function against its own source file only. The stages inline helpers
from other files (`neighbour_cells` of reference/table.py into the force walk of
reference/force.py, the kernels, the pair terms), so after an edit to a helper alone a
cached caller would go on running the helper as it was compiled before, silently
(docs/decisions.md, *The Numba cache and inlined helpers*: a walk that had lost a third of
its neighbours). Here the
cache lives in a folder named by a digest of every Python source the stages are compiled
from: any edit to any of them starts from a fresh folder, and going back to an earlier
version finds its folder again. The few most recently used folders are kept.

`use_source_keyed_cache` runs when twinsph is imported, before any stage is compiled. A
NUMBA_CACHE_DIR set by the user is left as it is (and Numba's own checks with it).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

#: Folders kept besides the current one (the most recently used).
KEEP = 4


def source_digest(folders) -> str:
    """A digest of the names and contents of every .py file under `folders`."""
    digest = hashlib.sha256()
    for folder in folders:
        for path in sorted(Path(folder).rglob("*.py")):
            digest.update(str(path.relative_to(folder)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def default_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "twinsph" / "numba"


def compiled_sources() -> list[Path]:
    """The folders of the packages with Numba stages: twinsph itself, twinsph.reference and
    twinsph.cpu (wherever the install put them: beside twinsph in a checkout, inside it in
    a wheel)."""
    import importlib.util

    folders = [Path(__file__).resolve().parent]
    for package in ("twinsph.reference", "twinsph.cpu"):
        spec = importlib.util.find_spec(package)
        if spec is not None and spec.origin:
            folders.append(Path(spec.origin).resolve().parent)
    return folders


def use_source_keyed_cache(folders=None, root: Path | None = None) -> Path | None:
    """Point Numba's cache at root/<digest of the sources under folders> (by default
    `compiled_sources()`); returns that folder (None where NUMBA_CACHE_DIR is set, no
    folder can be written, or Numba is not installed: the scene model and the cases need
    none)."""
    try:
        import numba
    except ImportError:
        return None

    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if folders is None:
        folders = compiled_sources()
    root = Path(root) if root is not None else default_root()
    folder = root / source_digest(folders)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # marks it the most recently used
    except OSError:
        return None  # Numba's default (beside the sources, or its user-wide folder)
    numba.config.CACHE_DIR = str(folder)
    others = sorted((p for p in root.iterdir() if p.is_dir() and p != folder),
                    key=lambda p: p.stat().st_mtime, reverse=True)
    for stale in others[KEEP:]:
        shutil.rmtree(stale, ignore_errors=True)
    return folder
