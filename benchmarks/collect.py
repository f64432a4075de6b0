"""Bring a device run's studies into the checkout: results, figures, the floor table.

    python -m benchmarks.collect PATH/bench_results.tar.gz [--dry-run]

benchmarks/gpu_check.sh packs the issue-6 studies into one archive (the device returns at
most 8 files). This unpacks it: every JSON goes to benchmarks/results/ named
<stem>-<date>.json (the date of its record; pytest-benchmark's per-round samples are
stripped, the statistics kept), the speed-up figures to docs/figures/, and
docs/figures/scaling.png is redrawn from the newest scaling JSON of each backend and
dimension in benchmarks/results/ (the reference's from this machine, the GPU's from the
run). The floor table with the achieved fractions is printed, for docs/steps/11-speed.md.
"""

from __future__ import annotations

import argparse
import json
import tarfile
from pathlib import Path

from .figures import plot_scaling
from .record import RESULTS, machine_tag

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"


def dated_name(name: str, record: dict) -> str:
    """'scaling-gpu-2d-H100.json' -> 'scaling-gpu-2d-H100-2026-12-13.json'."""
    date = str(record.get("date") or record.get("datetime") or "")[:10]
    stem = name[: -len(".json")]
    return f"{stem}-{date}.json" if date and not stem.endswith(date) else name


def newest_scaling(results: Path) -> list[dict]:
    """The newest scaling record of each (backend, dim, precision) in `results`."""
    newest: dict[tuple, dict] = {}
    for path in sorted(results.glob("scaling-*.json")):
        record = json.loads(path.read_text())
        key = (record.get("backend"), record.get("dim"), record["rows"][0].get("precision"))
        if key not in newest or record.get("date", "") > newest[key].get("date", ""):
            newest[key] = record
    return list(newest.values())


def collect(archive: Path, dry_run: bool = False) -> list[Path]:
    written = []
    with tarfile.open(archive) as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            name = Path(member.name).name
            data = tar.extractfile(member).read()
            if name.endswith(".json"):
                record = json.loads(data)
                cards = set()
                for bench in record.get("benchmarks", []):  # pytest-benchmark
                    bench.get("stats", {}).pop("data", None)
                    if bench.get("extra_info", {}).get("backend") == "gpu":
                        cards.add(bench["extra_info"]["device"])
                if len(cards) == 1 and "benchmarks" in record:  # name it by its card
                    name = f"{name[: -len('.json')]}-{machine_tag({'card': cards.pop()})}.json"
                target = RESULTS / dated_name(name, record)
                data = json.dumps(record, indent=1).encode()
            elif name.startswith("speedup") and name.endswith(".png"):
                target = FIGURES / name
            elif name.endswith(".md") or name.endswith(".png"):
                print(f"--- {name} ---")
                if name.endswith(".md"):
                    print(data.decode())
                continue
            else:
                continue
            written.append(target)
            if not dry_run:
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
    if not dry_run:
        records = newest_scaling(RESULTS)
        if records:
            written.append(plot_scaling(records, FIGURES / "scaling.png"))
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("archive", type=Path)
    parser.add_argument("--dry-run", action="store_true", help="list, write nothing")
    args = parser.parse_args(argv)
    if not args.archive.is_file():
        parser.error(f"archive={str(args.archive)!r} is not a file: expected the "
                     "bench_results.tar.gz of benchmarks/gpu_check.sh")
    for path in collect(args.archive, args.dry_run):
        print(("would write " if args.dry_run else "wrote ") + str(path))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
