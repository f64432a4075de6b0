"""Numba's cache is kept per version of the compiled sources (twinsph/compile_cache.py), so
that an edit to an inlined helper in one file reaches its cached callers in another."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import numba

from twinsph.compile_cache import KEEP, compiled_sources, source_digest, use_source_keyed_cache


def test_digest_follows_every_source_file(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    first = source_digest([tmp_path])
    assert source_digest([tmp_path]) == first
    (tmp_path / "notes.txt").write_text("not a source")
    assert source_digest([tmp_path]) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    edited = source_digest([tmp_path])
    assert edited != first
    (tmp_path / "sub" / "b.py").rename(tmp_path / "sub" / "c.py")
    assert source_digest([tmp_path]) not in (first, edited)


def test_the_stages_sources_are_twinsph_and_its_reference():
    names = [p.name for p in compiled_sources()]
    assert names[0] == "twinsph" and "reference" in names


def test_cache_folder_is_named_by_the_digest_and_old_ones_are_pruned(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    sources = tmp_path / "src"
    sources.mkdir()
    root = tmp_path / "cache"
    root.mkdir()
    for i in range(KEEP + 3):
        old = root / f"old{i}"
        old.mkdir()
        os.utime(old, (time.time() - 1000 + i, time.time() - 1000 + i))
    (sources / "m.py").write_text("z = 0\n")
    folder = use_source_keyed_cache([sources], root)
    assert folder == root / source_digest([sources])
    assert numba.config.CACHE_DIR == str(folder)
    kept = sorted(p.name for p in root.iterdir() if p != folder)
    assert kept == [f"old{i}" for i in range(3, KEEP + 3)]  # the most recently used


def test_a_cache_dir_set_by_the_user_is_left_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setattr(numba.config, "CACHE_DIR", "unchanged")
    assert use_source_keyed_cache([tmp_path], tmp_path / "cache") is None
    assert numba.config.CACHE_DIR == "unchanged"


HELPER = """
from numba import njit


@njit(cache=True, inline="always")
def reach():
    return {value}
"""
CALLER = """
from numba import njit

from .helper import reach


@njit(cache=True)
def stencil_width():
    return 2 * reach() + 1
"""
RUN = """
import sys
from pathlib import Path

sys.path.insert(0, {parent!r})
from twinsph.compile_cache import use_source_keyed_cache

use_source_keyed_cache([Path({package!r})], Path({cache!r}))
from stages.caller import stencil_width

print(stencil_width())
"""


def test_an_edited_inlined_helper_reaches_its_cached_caller(tmp_path):
    """The caller is cached, then only the helper's file changes: the next process
    compiles the caller again and sees the new helper."""
    package = tmp_path / "stages"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "caller.py").write_text(CALLER)
    script = tmp_path / "run.py"
    script.write_text(RUN.format(parent=str(tmp_path), package=str(package),
                                 cache=str(tmp_path / "cache")))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}

    def width(value):
        (package / "helper.py").write_text(textwrap.dedent(HELPER.format(value=value)))
        done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              env=env, check=True)
        return int(done.stdout.split()[-1])

    assert width(1) == 3
    assert width(1) == 3  # from the cache
    assert width(2) == 5  # the helper edited alone
    assert width(1) == 3  # back to the first version, its folder found again


def test_the_scene_model_and_the_cases_import_without_numba_or_cupy():
    """`import twinsph.scene, twinsph.cases` in a Python where Numba and CuPy cannot be
    imported: a scene can be built and resolved on a machine with neither."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('numba', 'cupy'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import twinsph.scene, twinsph.cases\n"
        "scene = twinsph.cases.get('dam-break', 2)\n"
        "print(scene.resolve().dx)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=str(__import__("pathlib").Path(__file__).resolve().parent.parent))
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) > 0
