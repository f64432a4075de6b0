"""The card's ceilings: device-to-device copy bandwidth and an FMA-bound kernel's FLOP rate.

    python -m benchmarks.ceilings [--out FILE] [--copy-mib 1024]

Two numbers every stage is measured against (benchmarks/floor.py turns them into each
stage's achieved fraction):

- bandwidth [bytes/s], counting bytes read plus bytes written: a device-to-device
  cudaMemcpyAsync and a grid-stride copy kernel (16-byte loads and stores) of a buffer far
  larger than the L2 cache; the better of the two is the ceiling;
- FLOP rate [FLOP/s] in float32 and float64: a kernel of independent fused multiply-add
  chains held in registers (2 FLOP per FMA), nothing read from memory in the loop.

Each is the best of several repeats timed between CUDA events after a warm-up. Writes
benchmarks/results/ceilings-<card>.json with the card, date, command and commit.
"""

from __future__ import annotations

import argparse

from .record import run_record, write_record

COPY_KERNEL = r"""
extern "C" __global__ void copy16(const float4* __restrict__ src, float4* __restrict__ dst,
                                  long long n) {
    for (long long i = blockIdx.x * (long long)blockDim.x + threadIdx.x; i < n;
         i += (long long)gridDim.x * blockDim.x)
        dst[i] = src[i];
}
"""

#: CHAINS independent FMA chains per thread, ITERATIONS rounds: 2 * CHAINS * ITERATIONS FLOP.
FMA_KERNEL = r"""
#define CHAINS 8
extern "C" __global__ void fma_chains(REAL* __restrict__ out, REAL a, REAL b, int iterations) {
    REAL acc[CHAINS];
#pragma unroll
    for (int c = 0; c < CHAINS; ++c) acc[c] = (REAL)(threadIdx.x + c);
    for (int i = 0; i < iterations; ++i) {
#pragma unroll
        for (int c = 0; c < CHAINS; ++c) acc[c] = fma(acc[c], a, b);
    }
    REAL sum = 0;
#pragma unroll
    for (int c = 0; c < CHAINS; ++c) sum += acc[c];
    out[blockIdx.x * blockDim.x + threadIdx.x] = sum;  // keeps the chains alive
}
"""
CHAINS = 8


def best_seconds(run, repeats: int) -> float:
    """The shortest of `repeats` timings of run() between CUDA events (after one warm-up)."""
    import cupy

    run()
    cupy.cuda.Device().synchronize()
    best = float("inf")
    for _ in range(repeats):
        start, end = cupy.cuda.Event(), cupy.cuda.Event()
        start.record()
        run()
        end.record()
        end.synchronize()
        best = min(best, cupy.cuda.get_elapsed_time(start, end) * 1e-3)
    return best


def device_facts() -> dict:
    """Multiprocessors, L2 size, clocks and the memory's theoretical bandwidth, where the
    runtime reports them (CUDA 13 dropped some fields from the properties struct)."""
    import cupy

    runtime = cupy.cuda.runtime
    props = runtime.getDeviceProperties(0)
    facts = {"multiprocessors": props.get("multiProcessorCount"),
             "l2_bytes": props.get("l2CacheSize"),
             "global_memory_bytes": props.get("totalGlobalMem")}
    # cudaDeviceAttr enum values (driver_types.h): ClockRate 13, MemoryClockRate 36,
    # GlobalMemoryBusWidth 37
    for name, attribute, key in (("sm_clock_khz", 13, "clockRate"),
                                 ("memory_clock_khz", 36, "memoryClockRate"),
                                 ("memory_bus_bits", 37, "memoryBusWidth")):
        try:
            facts[name] = int(runtime.deviceGetAttribute(attribute, 0))
        except Exception:
            facts[name] = props.get(key)
    if facts.get("memory_clock_khz") and facts.get("memory_bus_bits"):
        # double data rate: 2 transfers per clock, bus_bits / 8 bytes each
        facts["memory_theoretical_bytes_per_s"] = (
            2 * facts["memory_clock_khz"] * 1e3 * facts["memory_bus_bits"] / 8)
    return facts


def copy_bandwidth(mib: int, repeats: int) -> dict:
    import cupy

    n_bytes = mib * 2**20
    src = cupy.ones(n_bytes // 4, cupy.float32)
    dst = cupy.empty_like(src)
    runtime = cupy.cuda.runtime

    def memcpy():
        runtime.memcpyAsync(dst.data.ptr, src.data.ptr, n_bytes,
                            runtime.memcpyDeviceToDevice, cupy.cuda.get_current_stream().ptr)

    kernel = cupy.RawKernel(COPY_KERNEL, "copy16")
    n16 = n_bytes // 16
    sms = runtime.getDeviceProperties(0)["multiProcessorCount"]
    blocks = sms * 8

    def copy_kernel():
        kernel((blocks,), (256,), (src, dst, cupy.int64(n16)))

    out = {"buffer_bytes": n_bytes}
    for name, run in (("memcpy", memcpy), ("copy_kernel", copy_kernel)):
        seconds = best_seconds(run, repeats)
        out[f"{name}_bytes_per_s"] = 2 * n_bytes / seconds  # read + write
    if not bool((dst[:: max(1, dst.size // 1000)] == 1).all()):
        raise AssertionError("the copy kernel did not copy")
    out["bytes_per_s"] = max(out["memcpy_bytes_per_s"], out["copy_kernel_bytes_per_s"])
    return out


def fma_rate(precision: str, iterations: int, repeats: int) -> dict:
    import cupy

    real = "double" if precision == "float64" else "float"
    dtype = cupy.float64 if precision == "float64" else cupy.float32
    kernel = cupy.RawKernel(FMA_KERNEL.replace("REAL", real), "fma_chains")
    sms = cupy.cuda.runtime.getDeviceProperties(0)["multiProcessorCount"]
    threads, blocks = 256, sms * 16
    out_buf = cupy.empty(threads * blocks, dtype)
    a, b = dtype(0.999999), dtype(1e-7)

    def run():
        kernel((blocks,), (threads,), (out_buf, a, b, cupy.int32(iterations)))

    seconds = best_seconds(run, repeats)
    flops = 2.0 * CHAINS * iterations * threads * blocks
    if not bool(cupy.isfinite(out_buf).all()):
        raise AssertionError(f"the {precision} FMA kernel gave non-finite values")
    return {"flop_per_s": flops / seconds, "flop_per_launch": flops, "seconds": seconds,
            "threads": threads * blocks, "iterations": iterations, "chains": CHAINS}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copy-mib", type=int, default=1024,
                        help="copy buffer [MiB], far above the L2 (default 1024)")
    parser.add_argument("--fma-iterations", type=int, default=1 << 15)
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--out", default=None, help="JSON file or folder")
    parser.add_argument("--commit", default=None)
    args = parser.parse_args(argv)
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    if not ok:
        parser.error(f"the ceilings need a CUDA device: {detail}")
    record = run_record("ceilings", args.commit)
    record["device"] = device_facts()
    record["copy"] = copy_bandwidth(args.copy_mib, args.repeats)
    record["fma"] = {p: fma_rate(p, args.fma_iterations, args.repeats)
                     for p in ("float32", "float64")}
    copy = record["copy"]
    print(f"{record['card']}: copy {copy['bytes_per_s'] / 1e12:.2f} TB/s read+write "
          f"(memcpy {copy['memcpy_bytes_per_s'] / 1e12:.2f}, kernel "
          f"{copy['copy_kernel_bytes_per_s'] / 1e12:.2f}); theoretical "
          f"{record['device'].get('memory_theoretical_bytes_per_s', 0) / 1e12:.2f} TB/s")
    for p, fma in record["fma"].items():
        print(f"  FMA {p}: {fma['flop_per_s'] / 1e12:.1f} TFLOP/s")
    print(f"wrote {write_record(record, args.out, 'ceilings')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
