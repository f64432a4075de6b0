"""What `pip install .` puts in site-packages: every subpackage of the source tree.

setuptools installs only the packages pyproject.toml names, and an editable install hides a
missing one (it imports from the tree), so a new folder of `twinsph` can be left out of a
plain install without any other test noticing.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_source_folder_with_an_init_is_an_installed_package():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = setuptools["package-dir"]  # package name -> source folder
    listed = set(setuptools["packages"])
    found = set()
    for top, folder in folders.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT / folder)
            found.add(".".join((top, *relative.parts)))
    assert found - listed == set(), (
        f"folders with an __init__.py that pyproject.toml's packages leave out: "
        f"{sorted(found - listed)}")
