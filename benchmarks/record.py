"""The record every benchmark result carries: machine (card and CPU), date, command, commit.

A result without these cannot be compared with another, so every script of benchmarks/
builds its JSON from `run_record` and writes it with `write_record`. The device machine may
have no git: the commit can be passed in (`--commit`, or TWINSPH_GIT_COMMIT).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import sys
from pathlib import Path

from twinsph.output import git_commit, versions

RESULTS = Path(__file__).resolve().parent / "results"


def cpu_name() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what `platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def card_name() -> str | None:
    """The CUDA device's name, or None where CuPy sees none."""
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    return detail if ok else None


def commit_of(given: str | None = None) -> str:
    """`given`, else TWINSPH_GIT_COMMIT, else `git rev-parse HEAD`, else 'unknown'."""
    return given or os.environ.get("TWINSPH_GIT_COMMIT") or git_commit()


def run_record(benchmark: str, commit: str | None = None, with_card: bool = True) -> dict:
    """The header of a result: what ran, where, when, from which commit."""
    record = {
        "benchmark": benchmark,
        "card": card_name() if with_card else None,
        "cpu": cpu_name(),
        "cpu_count": os.cpu_count(),
        "node": platform.node(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": "python -m benchmarks." + benchmark + " " + " ".join(sys.argv[1:]),
        "git_commit": commit_of(commit),
        "versions": versions(),
    }
    if record["card"] is not None:
        import cupy

        record["versions"]["cupy"] = cupy.__version__
        record["versions"]["cuda_runtime"] = cupy.cuda.runtime.runtimeGetVersion()
    return record


def machine_tag(record: dict) -> str:
    """A short file-name tag: the card (e.g. 'H100-80GB-HBM3') or the node name."""
    name = record.get("card") or record.get("node") or "machine"
    for prefix in ("NVIDIA ", "Tesla "):
        name = name.replace(prefix, "")
    return "".join(c if c.isalnum() or c in "-." else "-" for c in name).strip("-")


def write_record(record: dict, out: str | Path | None, stem: str) -> Path:
    """Write `record` as JSON to `out` (a file, or a folder), default benchmarks/results/
    `stem`-`machine`.json; returns the path."""
    name = f"{stem}-{machine_tag(record)}.json"
    path = Path(out) if out is not None else RESULTS / name
    if path.is_dir() or (out is not None and str(out).endswith(os.sep)):
        path = path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2))
    return path
