#!/usr/bin/env bash
# The validation on the GPU: each case against its data at the fine resolutions, the stress
# tests, run time against error. Run on the device machine ($OUT is where its files come
# back from; elsewhere they go to benchmarks/results/local):
#
#   bash benchmarks/gpu_validation.sh                       # tests, validation, stress, sweep
#   GPU_VALIDATION_PARTS="validation" bash benchmarks/gpu_validation.sh
#   GPU_VALIDATION_CASES="dam-break taylor-green" GPU_VALIDATION_PARTS=validation bash benchmarks/gpu_validation.sh
#   GPU_VALIDATION_STRESS_ARGS="--only hydrostatic-long dam-break-long precision" GPU_VALIDATION_PARTS=stress ...
#   GPU_VALIDATION_SWEEPS="dam-break taylor-green" GPU_VALIDATION_SWEEP_ARGS="--precisions float32" ...
#
# Estimated H100 time (benchmarks/cost.py; float32, ~0.3 ms per step floor), plus ~2 s of
# kernel compilation per new scheme configuration on a fresh machine: GPU tests of
# test_validation/test_stress ~15 s; validation of the six cases at their GPU resolutions
# ~160 s (hydrostatic 16/32/64 for 10 s alone ~60 s); stress ~90 s; the dam-break sweep
# (float32 and float64) ~75 s. Two calls keep each well under 10 minutes:
#   GPU_VALIDATION_PARTS="tests validation" ...   then   GPU_VALIDATION_PARTS="stress sweep" ... `python -m benchmarks.X ... --dry-run` prints each part's
# runs and estimate without running. The results (tables, JSON, figures) are packed into
# $OUT/gpu_validation_results.tar.gz (benchmarks/results/..., docs/figures/...), the log into
# $OUT/gpu_validation.log; unpack at the repository root to commit them.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-benchmarks/results/local}"
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
PARTS="${GPU_VALIDATION_PARTS:-tests validation stress sweep}"
CASES="${GPU_VALIDATION_CASES:-dam-break dam-break-square buchner hydrostatic taylor-green water-entry}"
SWEEPS="${GPU_VALIDATION_SWEEPS:-dam-break}"
SCRATCH="$(mktemp -d)"
mkdir -p "$SCRATCH/benchmarks/results" "$SCRATCH/docs/figures"
LOG="$OUT/gpu_validation.log"

python -m pip install --no-deps --no-build-isolation -e . -q 2>&1 | tail -2
nvidia-smi -L 2>&1 | tee "$LOG"
status=0
for part in $PARTS; do
    start=$(date +%s)
    case "$part" in
    tests)
        python -m pytest -m gpu tests/test_validation.py tests/test_stress.py -v -rA 2>&1 \
            | tee -a "$LOG" || status=1 ;;
    validation)
        for c in $CASES; do
            python -m benchmarks.validation "$c" --backend gpu \
                --out "$SCRATCH/benchmarks/results" --figures "$SCRATCH/docs/figures" 2>&1 \
                | tee -a "$LOG" || status=1
        done
        python -m benchmarks.validation summary --backend gpu --out "$SCRATCH/benchmarks/results" \
            2>&1 | tee -a "$LOG" ;;
    stress)
        python -m benchmarks.stress --backend gpu --out "$SCRATCH/benchmarks/results" \
            ${GPU_VALIDATION_STRESS_ARGS:-} 2>&1 \
            | tee -a "$LOG" || status=1 ;;
    sweep)
        # the reference's sweep beside it, so that the Pareto figure shows both backends
        cp benchmarks/results/sweep-*-reference.json "$SCRATCH/benchmarks/results/" 2>/dev/null
        for c in $SWEEPS; do
            python -m benchmarks.sweep "$c" --backend gpu ${GPU_VALIDATION_SWEEP_ARGS:-} \
                --out "$SCRATCH/benchmarks/results" --figures "$SCRATCH/docs/figures" 2>&1 \
                | tee -a "$LOG" || status=1
        done ;;
    *) echo "unknown part $part (expected tests validation stress sweep)" | tee -a "$LOG"
       status=1 ;;
    esac
    echo "== part $part: $(( $(date +%s) - start )) s" | tee -a "$LOG"
    tar -czf "$OUT/gpu_validation_results.tar.gz" -C "$SCRATCH" benchmarks docs
done
exit $status
