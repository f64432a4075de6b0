"""The host stand-in for CuPy (tests/host_cuda.py) that TWINSPH_HOST_CUDA=1 runs the gpu
tests on: its launches honour the grid, the block and __syncthreads, and it refuses the
arguments a card would misread."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

if shutil.which("g++") is None:
    pytest.skip("needs g++ (the host emulation compiles the kernels with it)",
                allow_module_level=True)

import host_cuda  # noqa: E402

BLOCK_MAX = r"""
#define THREADS 64
extern "C" __global__ void block_max(const REAL* __restrict__ values,  // input: (n,)
                                     REAL* __restrict__ largest,       // output: (blocks,)
                                     int n)
{
    __shared__ REAL part[THREADS];
    const int t = threadIdx.x;
    REAL best = R(-1e30);
    for (int i = blockIdx.x * blockDim.x + t; i < n; i += gridDim.x * blockDim.x)
        best = fmax(best, values[i]);
    part[t] = best;
    __syncthreads();
    for (int half = THREADS / 2; half > 0; half /= 2) {
        if (t < half) part[t] = fmax(part[t], part[t + half]);
        __syncthreads();
    }
    if (t == 0) largest[blockIdx.x] = part[0];
}

extern "C" __global__ void scale(REAL* __restrict__ values, REAL factor, int n)
{
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
#if DOUBLE_IT
    factor *= R(2.0);
#endif
    values[i] *= factor;
}
"""


@pytest.fixture(scope="module")
def cp():
    return host_cuda.make_module()


def module(cp, real="double", *defines):
    code = "#define R(x) ((REAL)(x))\n" + BLOCK_MAX
    return cp.RawModule(code=code, options=("-std=c++17", f"-DREAL={real}", *defines))


def test_a_block_reduction_meets_at_every_barrier(cp):
    values = cp.asarray(np.random.default_rng(1).normal(size=1000))
    largest = cp.zeros(4, cp.float64)
    module(cp).get_function("block_max")((4,), (64,), (values, largest, np.int32(1000)))
    expected = [values.get()[np.arange(1000) % 256 // 64 == b].max() for b in range(4)]
    assert np.array_equal(largest.get(), expected)


def test_the_defines_reach_the_kernel_and_threads_past_n_do_nothing(cp):
    values = cp.asarray(np.arange(10.0, dtype=np.float32))
    kernel = module(cp, "float", "-DDOUBLE_IT=1").get_function("scale")
    kernel((1,), (32,), (values, np.float32(1.5), np.int32(10)))
    assert np.array_equal(values.get(), np.arange(10.0, dtype=np.float32) * 3)


@pytest.mark.parametrize("args,message", [
    ((np.zeros(4, np.float32), np.float64(1.0), np.int32(4)), "'values' is a double*"),
    ((np.zeros(4), np.float32(1.0), np.int32(4)), "'factor' is a double"),
    ((np.zeros(4), np.float64(1.0), 4), "'n' is a int"),
    ((np.zeros(4), np.float64(1.0)), "takes 3 arguments"),
])
def test_arguments_a_card_would_misread_are_refused(cp, args, message):
    kernel = module(cp).get_function("scale")
    with pytest.raises(TypeError, match=message):
        kernel((1,), (4,), tuple(cp.asarray(a) if isinstance(a, np.ndarray) else a
                                 for a in args))


def test_empty_arrays_hold_no_plausible_numbers(cp):
    assert np.isnan(cp.empty(3, cp.float32).get()).all()
    assert (cp.empty(3, cp.int32).get() == -1).all()
