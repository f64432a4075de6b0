#!/usr/bin/env bash
# The GPU check, run on a machine with a CUDA device (the device machine: $OUT is where its
# files come back from; elsewhere they go to benchmarks/results/local).
#
#   bash benchmarks/gpu_check.sh            # tests, then timings
#   TWINSPH_BENCH_ONLY=1 bash benchmarks/gpu_check.sh
#   TWINSPH_BENCH_SIZES="1e4 1e5" bash benchmarks/gpu_check.sh
#
# 1. installs the project (pip -e, no dependencies: the image has them);
# 2. prints the card (nvidia-smi -L);
# 3. runs every GPU test (all of tests/ marked gpu), output tee'd to $OUT/gpu_tests.log;
# 4. times one full time step of a 2D dam break at ~1e4, ~1e5, ~1e6 particles on the GPU
#    (float32 and float64: median of 7 timed batches of steps after warm-up, between CUDA
#    events, so the device's own queue is included) and on the serial reference on the
#    same machine (median of a few steps after warm-up at 1e4 and 1e5; at 1e6 only 2 steps,
#    each of which takes seconds), and writes $OUT/gpu_bench.json (card, date, command,
#    git commit, ns per particle-step);
# 5. the speed studies (unless TWINSPH_NO_STUDIES is set; TWINSPH_STUDIES picks some
#    of "ceilings dualsphysics scaling speedup floor stages speedup3d memory onepass
#    cells skin"; the default leaves out the last four), into a scratch folder
#    (TWINSPH_BENCH_DIR to keep it), packed after each one into $OUT/bench_results.tar.gz
#    (the device returns at most 8 files), their log in $OUT/bench.log: the card's ceilings
#    (benchmarks/ceilings.py), the GPU scaling study in 2D (1e4..1e7) and 3D (1e4..5e6)
#    (benchmarks/scaling.py), the speed-up study (float32 and float64 over the reference,
#    1e4..1e6 in 2D, benchmarks/speedup.py), the floor table with each stage's achieved
#    fraction (benchmarks/floor.py), the stage benchmarks (pytest-benchmark, both
#    backends, benchmarks/test_bench_stages.py) and a 3D speed-up (1e4..1e6). About 5
#    minutes on an H100 on top of the ~100 s above. "memory": the 3D float32 dam break at
#    1e7 and at 1e8 (benchmarks/big_scene.py: live and held bytes per particle; ~3 min;
#    TWINSPH_MEMORY_1E7="" leaves out the 1e7 run). "onepass": the float32 one-pass dam
#    breaks of benchmarks/onepass_float32.py (~1 min). "cells": the one-pass dam breaks of benchmarks/dualsphysics.py on cells of
#    2h and of h (cells_per_support 1 and 2; TWINSPH_CELLS_DIMS narrows it; ~2 min). "skin":
#    the one-pass dam breaks with a table skin (table_skin 0 to 0.3 h in 2D, 0 and 0.1 in
#    3D; TWINSPH_SKINS_2D, TWINSPH_SKINS_3D, TWINSPH_SKIN_CELLS_2D, TWINSPH_SKIN_CELLS_3D),
#    timed after TWINSPH_SKIN_DEVELOPED (0.2) simulated seconds of flow (~4 min); in 2D
#    with delta_lagged, without which the float32 one-pass run stops near t = 0.07 s.
#    "faults": benchmarks/fault_matrix.py on the GPU (TWINSPH_FAULTS_BOUNDARY, default adami;
#    TWINSPH_FAULTS_S seconds in all, default 400; TWINSPH_FAULTS_ROW_S a row, default 60),
#    written to $OUT/fault_matrix.json after every row.
#    TWINSPH_BENCH_SIZES="" leaves out step 4. TWINSPH_GIT_COMMIT names the
#    commit where the machine has no git.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-benchmarks/results/local}"
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
command_line="$0 $*"

python -m pip install --no-deps --no-build-isolation -e . -q 2>&1 | tail -2
nvidia-smi -L | tee "$OUT/nvidia-smi.txt"

status=0
if [ -z "${TWINSPH_BENCH_ONLY:-}" ]; then
    # TWINSPH_TEST_ARGS as the shell would split it, quotes kept (-k "a or b")
    eval "set -- ${TWINSPH_TEST_ARGS:-}"
    python -m pytest -m gpu tests/ -v -rA -p no:cacheprovider "$@" 2>&1 \
        | tee "$OUT/gpu_tests.log"
    status=${PIPESTATUS[0]}
fi

python - "$OUT" "$command_line" <<'PY' 2>&1 | tee "$OUT/gpu_bench.log"
import datetime
import json
import os
import statistics
import subprocess
import sys
import time

import cupy

from twinsph import Simulation, cases

out, command = sys.argv[1], sys.argv[2]
sizes = [float(s) for s in os.environ.get("TWINSPH_BENCH_SIZES", "1e4 1e5 1e6").split()]
COLUMN = 0.146  # dam-break column width a [m]; the column is a x 2a, so N_fluid = 2 (a/dx)^2


def scene_for(n_fluid):
    dx = COLUMN * (2.0 / n_fluid) ** 0.5
    return cases.get("dam-break", 2, dx=dx)


def time_gpu(scene, precision, batch, repeats=7):
    pool = cupy.get_default_memory_pool()
    pool.free_all_blocks()
    before = pool.used_bytes()
    sim = Simulation(scene, backend="gpu", precision=precision)
    time_gpu.bytes_per_particle = (pool.used_bytes() - before) / sim.particle_counts["total"]
    for _ in range(20):  # warm-up: CuPy's pool, caches, the clocks of the card
        sim.step()
    cupy.cuda.Device().synchronize()
    start, end = cupy.cuda.Event(), cupy.cuda.Event()
    per_step, enqueue = [], []
    for _ in range(repeats):
        start.record()
        t0 = time.perf_counter()
        for _ in range(batch):
            sim.step()
        enqueue.append((time.perf_counter() - t0) / batch)
        end.record()
        end.synchronize()
        per_step.append(cupy.cuda.get_elapsed_time(start, end) * 1e-3 / batch)
    sim._read_clock()
    sim._check()
    return (sim.particle_counts["total"], statistics.median(per_step), per_step,
            statistics.median(enqueue))


def time_reference(scene, steps):
    sim = Simulation(scene, backend="reference")
    sim.step()  # warm-up (the first advect compiles)
    per_step = []
    for _ in range(steps):
        t0 = time.perf_counter()
        sim.step()
        per_step.append(time.perf_counter() - t0)
    return sim.particle_counts["total"], statistics.median(per_step), per_step


rows = []
for size in sizes:
    scene = scene_for(size)
    for precision in ("float32", "float64"):
        batch = 50 if size <= 2e5 else 10
        n, median, samples, enqueue = time_gpu(scene, precision, batch)
        rows.append({"backend": "gpu", "precision": precision, "n_particles": n,
                     "h_over_dx": 1.5,
                     "seconds_per_step": median, "ns_per_particle_step": median / n * 1e9,
                     "device_bytes_per_particle": time_gpu.bytes_per_particle,
                     "host_enqueue_s_per_step": enqueue,
                     "samples_s": samples, "steps_per_sample": batch})
        print(f"gpu {precision} N={n}: {median * 1e3:.3f} ms/step, "
              f"{median / n * 1e9:.2f} ns/particle-step (host enqueue "
              f"{enqueue * 1e3:.3f} ms/step)", flush=True)
    steps = 10 if size <= 2e4 else (4 if size <= 2e5 else 2)
    n, median, samples = time_reference(scene, steps)
    rows.append({"backend": "reference", "precision": "float64", "n_particles": n,
                 "seconds_per_step": median, "ns_per_particle_step": median / n * 1e9,
                 "samples_s": samples, "steps_per_sample": 1})
    print(f"reference N={n}: {median * 1e3:.1f} ms/step, {median / n * 1e9:.1f} "
          f"ns/particle-step ({steps} steps)", flush=True)

# DualSPHysics's 2D dam break runs Wendland at h/dp = 1.414: the same at the largest size.
for precision in ("float32", "float64") if sizes else ():
    scene = cases.get("dam-break", 2, dx=COLUMN * (2.0 / max(sizes)) ** 0.5, h_over_dx=1.414)
    n, median, samples, enqueue = time_gpu(scene, precision, 10)
    rows.append({"backend": "gpu", "precision": precision, "n_particles": n, "h_over_dx": 1.414,
                 "seconds_per_step": median, "ns_per_particle_step": median / n * 1e9,
                 "device_bytes_per_particle": time_gpu.bytes_per_particle,
                 "host_enqueue_s_per_step": enqueue, "samples_s": samples,
                 "steps_per_sample": 10})
    print(f"gpu {precision} h/dx=1.414 N={n}: {median / n * 1e9:.2f} ns/particle-step",
          flush=True)

props = cupy.cuda.runtime.getDeviceProperties(0)
name = props["name"].decode() if isinstance(props["name"], bytes) else str(props["name"])
commit = os.environ.get("TWINSPH_GIT_COMMIT")
if not commit:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
    except Exception:
        commit = "unknown"
record = {
    "card": name,
    "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    "command": command,
    "git_commit": commit,
    "cupy": cupy.__version__,
    "cuda_runtime": cupy.cuda.runtime.runtimeGetVersion(),
    "case": "dam-break 2D (twinsph.cases), from rest",
    "timing": "GPU: median of 7 batches of steps between CUDA events after 20 warm-up "
              "steps (host_enqueue: the host's time to issue a step; when it is close to "
              "the step time, the step is bound by Python and launch overhead, not the "
              "card); reference: median of single steps (host clock) after one warm-up step",
    "rows": rows,
}
with open(os.path.join(out, "gpu_bench.json"), "w") as f:
    json.dump(record, f, indent=2)
print()
print(f"{'backend':>10} {'precision':>9} {'h/dx':>6} {'N':>9} {'ms/step':>10} "
      f"{'ns/(particle step)':>19} {'B/particle':>10}")
for r in rows:
    print(f"{r['backend']:>10} {r['precision']:>9} {r.get('h_over_dx', 1.5):>6} "
          f"{r['n_particles']:>9} {r['seconds_per_step'] * 1e3:>10.3f} "
          f"{r['ns_per_particle_step']:>19.2f} {r.get('device_bytes_per_particle', 0):>10.0f}")
PY

if [ -z "${TWINSPH_NO_STUDIES:-}" ]; then
    studies="${TWINSPH_STUDIES:-ceilings dualsphysics scaling speedup floor stages speedup3d}"
    # outside $OUT (the device returns at most 8 files): only the packed copy goes back
    BENCH="${TWINSPH_BENCH_DIR:-$(mktemp -d)/bench}"
    mkdir -p "$BENCH"
    pack() {  # after every study, so a run cut short still returns what it finished
        tar -czf "$OUT/bench_results.tar.gz" -C "$(dirname "$BENCH")" "$(basename "$BENCH")"
    }
    wants() { case " $studies " in *" $1 "*) return 0 ;; *) return 1 ;; esac; }
    {
        echo "studies: $studies ($(date -u +%FT%TZ))"
        if wants ceilings; then
            timeout 120 python -m benchmarks.ceilings --out "$BENCH/"
            pack
        fi
        if wants dualsphysics; then  # issue 6's targets: DualSPHysics's 2D and 3D dam breaks
            timeout 200 python -m benchmarks.dualsphysics --out "$BENCH/"
            pack
        fi
        if wants scaling; then
            references=$(ls benchmarks/results/scaling-reference-*.json 2>/dev/null)
            timeout 200 python -m benchmarks.scaling --backend gpu --dim 2 \
                --sizes 1e4 3e4 1e5 3e5 1e6 3e6 1e7 --min-time 0.5 \
                --out "$BENCH/" --figure "$BENCH/scaling.png" --with $references
            pack
            timeout 200 python -m benchmarks.scaling --backend gpu --dim 3 \
                --sizes 1e4 3e4 1e5 3e5 1e6 2e6 5e6 --min-time 0.5 \
                --out "$BENCH/" --figure "$BENCH/scaling.png" \
                --with $(ls "$BENCH"/scaling-gpu-2d-*.json 2>/dev/null) $references
            pack
        fi
        if wants speedup; then
            timeout 240 python -m benchmarks.speedup --dim 2 --sizes 1e4 3e4 1e5 3e5 1e6 \
                --out "$BENCH/" --figure "$BENCH/speedup.png"
            pack
        fi
        if wants floor; then  # fractions: the ceilings and the GPU rows of the same N
            inputs=""
            ceilings=$(ls "$BENCH"/ceilings-*.json 2>/dev/null | head -1)
            [ -n "$ceilings" ] && inputs="--ceilings $ceilings"
            measured=$(ls "$BENCH"/scaling-gpu-*.json "$BENCH"/speedup-*.json 2>/dev/null)
            [ -n "$measured" ] && inputs="$inputs --measured $measured"
            timeout 120 python -m benchmarks.floor $inputs --out "$BENCH/" \
                --markdown "$BENCH/floor.md"
            pack
        fi
        if wants stages; then
            timeout 240 python -m pytest benchmarks/test_bench_stages.py --benchmark-only \
                --benchmark-max-time=0.25 --benchmark-min-rounds=5 \
                --benchmark-json="$BENCH/bench_stages.json" \
                --benchmark-columns=median,iqr,rounds --benchmark-sort=name -q -p no:cacheprovider
            pack
        fi
        if wants speedup3d; then  # 3D: the reference takes ~10 s a step at 1e6
            timeout 200 python -m benchmarks.speedup --dim 3 --sizes 1e4 1e5 1e6 \
                --out "$BENCH/" --figure "$BENCH/speedup-3d.png"
            pack
        fi
        if wants cells; then  # DualSPHysics's dam breaks on cells of 2h and of h (REACH 2)
            # shellcheck disable=SC2086  # the dims are words
            timeout 240 python -m benchmarks.dualsphysics --dims ${TWINSPH_CELLS_DIMS:-3 2} \
                --integrators verlet-dualsphysics --boundaries repulsive \
                --cells-per-support 1 2 --out "$BENCH/dualsphysics-cells.json"
            pack
        fi
        if wants skin; then  # DualSPHysics's dam breaks with tables kept (table_skin)
            # shellcheck disable=SC2086  # the skins are words
            timeout 200 python -m benchmarks.dualsphysics --dims 2 \
                --integrators verlet-dualsphysics --cells-per-support ${TWINSPH_SKIN_CELLS_2D:-2 1} \
                --table-skins ${TWINSPH_SKINS_2D:-0 0.1 0.2 0.3} --delta-lagged \
                --developed "${TWINSPH_SKIN_DEVELOPED:-0.2}" --out "$BENCH/dualsphysics-skin-2d.json"
            # shellcheck disable=SC2086
            timeout 150 python -m benchmarks.dualsphysics --dims 3 \
                --integrators verlet-dualsphysics --cells-per-support ${TWINSPH_SKIN_CELLS_3D:-3} \
                --table-skins ${TWINSPH_SKINS_3D:-0 0.1} \
                --developed "${TWINSPH_SKIN_DEVELOPED:-0.2}" --out "$BENCH/dualsphysics-skin-3d.json"
            pack
        fi
        if wants memory; then  # issue 6: bytes per particle of a 3D float32 scene, 1e8 on one card
            if [ -n "${TWINSPH_MEMORY_1E7-1}" ]; then
                timeout 60 python -m benchmarks.big_scene --size 1e7 --steps 5 \
                    --out "$BENCH/big_scene-3d-1e7.json"
            fi
            timeout 150 python -m benchmarks.big_scene --size 1e8 --steps 3 \
                --out "$BENCH/big_scene-3d-1e8.json"
            pack
        fi
        if wants faults; then  # every shipped case with walls that carry pressure, run to its end
            timeout "${TWINSPH_FAULTS_S:-400}" python -m benchmarks.fault_matrix --backend gpu \
                --boundary "${TWINSPH_FAULTS_BOUNDARY:-adami}" \
                --budget-s "$(( ${TWINSPH_FAULTS_S:-400} - 20 ))" --row-s "${TWINSPH_FAULTS_ROW_S:-60}" \
                --out "$OUT/fault_matrix.json"
            pack
        fi
        if wants onepass; then  # where the float32 one-pass runs stop, and delta_lagged
            timeout 150 python -m benchmarks.onepass_float32 "$BENCH/onepass_float32.json"
            pack
        fi
        echo "studies done ($(date -u +%FT%TZ))"
    } 2>&1 | tee "$OUT/bench.log"
    pack
    tar -tzf "$OUT/bench_results.tar.gz"
fi
exit "$status"
