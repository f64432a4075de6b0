"""Shared pytest setup: tests marked `gpu` are skipped, with the reason CuPy gives, where
no GPU is available. (Run from a checkout, twinsph/__init__.py finds the subpackages that
pyproject.toml maps from reference/, gpu/ and cases/.)"""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    gpu_items = [item for item in items if item.get_closest_marker("gpu") is not None]
    if not gpu_items:
        return  # do not import CuPy for a run without GPU tests
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    if ok:
        return
    skip = pytest.mark.skip(reason=f"needs a CUDA device: {detail}")
    for item in gpu_items:
        item.add_marker(skip)
