#!/usr/bin/env bash
# Two trees timed in turn on one card: `python -m benchmarks.dualsphysics` on a baseline
# copy of the project (BASELINE, default .baseline: e.g. `git archive <commit> | tar -x -C
# .baseline`) and on this tree, ROUNDS times each, interleaved, so that both see the same
# card in the same state. Results: $OUT/ab-{baseline,this}-<round>.json and $OUT/ab.log.
#
#   BASELINE=.baseline ROUNDS=2 bash benchmarks/gpu_ab.sh --dims 2 3 --boundaries repulsive dbc
#
# Any arguments go to benchmarks.dualsphysics (its --out is set here).
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-benchmarks/results/local}"
BASELINE="${BASELINE:-.baseline}"
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
here=$(pwd)
for round in $(seq 1 "${ROUNDS:-2}"); do
    for tree in baseline this; do
        dir=$here
        [ "$tree" = baseline ] && dir=$here/$BASELINE
        echo "== round $round: $tree ($dir)" | tee -a "$OUT/ab.log"
        (cd "$dir" && python -m benchmarks.dualsphysics "$@" \
            --out "$OUT/ab-$tree-$round.json") 2>&1 | tail -12 | tee -a "$OUT/ab.log"
    done
done
python - "$OUT" <<'PY' | tee -a "$OUT/ab.log"
import glob, json, statistics, sys
out = sys.argv[1]
table = {}
for path in sorted(glob.glob(f"{out}/ab-*-*.json")):
    tree = path.rsplit("/", 1)[1].split("-")[1]
    for row in json.load(open(path))["rows"]:
        key = (row["dim"], row["integrator"], row["boundary"], row["cells_per_support"])
        table.setdefault(key, {}).setdefault(tree, []).append(row["ns_per_particle_step"])
print("dim integrator boundary cells  baseline  this  this/baseline (medians, ns per particle-step)")
for key, trees in sorted(table.items()):
    b, t = statistics.median(trees.get("baseline", [0])), statistics.median(trees.get("this", [0]))
    print(*key, f"{b:.3f} {t:.3f} {t / b if b else float('nan'):.3f}")
PY
