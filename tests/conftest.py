"""Shared pytest setup: tests marked `gpu` are skipped, with the reason CuPy gives, where
no GPU is available. With TWINSPH_HOST_CUDA=1 they run on the host instead: tests/host_cuda.py
stands in for CuPy and compiles the kernels of gpu/ with g++ (what that can and cannot
check is said there). (Run from a checkout, twinsph/__init__.py finds the subpackages that
pyproject.toml maps from reference/, gpu/ and cases/.)"""

from __future__ import annotations

import os
import sys

import pytest

if os.environ.get("TWINSPH_HOST_CUDA", "0") == "1":
    sys.path.insert(0, os.path.dirname(__file__))
    import host_cuda

    host_cuda.install()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    gpu_items = [item for item in items if item.get_closest_marker("gpu") is not None]
    if not gpu_items:
        return  # do not import CuPy for a run without GPU tests
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    if ok and os.environ.get("TWINSPH_HOST_CUDA", "0") == "1":
        skip = pytest.mark.skip(reason="needs a card: not emulated on the host "
                                       "(tests/host_cuda.py)")
        for item in gpu_items:
            if item.get_closest_marker("card") is not None:
                item.add_marker(skip)
        return
    if ok:
        return
    skip = pytest.mark.skip(reason=f"needs a CUDA device: {detail}")
    for item in gpu_items:
        item.add_marker(skip)
