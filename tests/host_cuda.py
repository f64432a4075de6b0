"""The GPU backend run on the host: a stand-in `cupy` whose arrays are NumPy arrays and
whose RawModule compiles the CUDA sources of gpu/ with g++ as host C++.

Why: the device is lent a few minutes a session, and some sessions get none. With
`TWINSPH_HOST_CUDA=1` (tests/conftest.py) the tests marked `gpu` run here instead, on the
same kernels, so a change to gpu/ meets its equivalence tests before it meets a card. What
this checks and what it cannot:
- it runs every kernel's arithmetic and control flow, the Python side of gpu/ (launch
  arguments, buffers, the gather's bookkeeping) and checks each launch's arguments against
  the kernel's signature more strictly than CuPy does: an array of the wrong dtype, or a
  scalar of the wrong width, is an error here (on a card it is a wrong result);
- a kernel runs thread by thread, block by block. `__syncthreads` is honoured (a block whose
  kernel calls it runs its threads as fibers that meet at each barrier), warp votes see a
  warp of one thread, atomics are plain read-modify-writes. So it cannot see races, warp
  divergence, the card's fused multiply-adds (float32 bits differ from the card's) or
  anything about speed; CUDA graphs are not emulated (a capture raises).
Compiled modules are cached by source and options under TWINSPH_HOST_CUDA_CACHE (default:
a folder in the system's temporary directory).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import subprocess
import sys
import tempfile
import time
import types
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEVICE_NAME = "host emulation (g++)"

# The CUDA built-ins the kernels of gpu/ use, for a host compiler. One block runs at a time:
# `__shared__` arrays are function statics, and a kernel with barriers runs its threads as
# ucontext fibers, each switched out at `__syncthreads` until every live thread is there.
SHIM = r"""
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <vector>
#include <csetjmp>
#include <setjmp.h>
#include <ucontext.h>
using std::min;
using std::max;
using std::sqrt; using std::pow; using std::fabs; using std::fmax; using std::fmin;
using std::floor; using std::ceil; using std::exp; using std::sin; using std::cos;
using std::isfinite; using std::isnan;
struct hc_dim3 { unsigned x = 0, y = 0, z = 0; };
static hc_dim3 threadIdx, blockIdx, blockDim, gridDim;
#define __global__
#define __device__
#define __host__
#define __forceinline__ inline
#define __restrict__ __restrict
#define __shared__ static
static inline double __longlong_as_double(long long bits) {
    double out; std::memcpy(&out, &bits, sizeof out); return out;
}
static inline long long __double_as_longlong(double value) {
    long long out; std::memcpy(&out, &value, sizeof out); return out;
}
// a warp of one thread: the vote is the thread's own predicate
static inline unsigned __activemask() { return 0xffffffffu; }
static inline int __any_sync(unsigned, int predicate) { return predicate != 0; }
static inline int __all_sync(unsigned, int predicate) { return predicate != 0; }
template <class T, class U> static inline T atomicAdd(T* address, U value) {
    T old = *address; *address = old + (T)value; return old;
}
template <class T, class U> static inline T atomicMin(T* address, U value) {
    T old = *address; if ((T)value < old) *address = (T)value; return old;
}
template <class T, class U> static inline T atomicMax(T* address, U value) {
    T old = *address; if ((T)value > old) *address = (T)value; return old;
}

// ---- fibers for the threads of a block with barriers. Each thread slot is a fiber with
// its own stack, made once (ucontext) and switched with _setjmp/_longjmp (no system call).
// A fiber runs the kernel's body for its thread, block after block: the scheduler resumes
// every unfinished fiber in turn, each up to its next barrier or the end of the body, until
// all have finished the block.
struct hc_fiber {
    jmp_buf jump; ucontext_t context; std::vector<char> stack;
    bool started = false, finished = false; hc_dim3 thread;
};
static jmp_buf hc_scheduler;
static ucontext_t hc_scheduler_context;
static std::vector<hc_fiber> hc_fibers;
static int hc_current = -1;
static std::function<void()> hc_body;
static void hc_yield() {
    if (!_setjmp(hc_fibers[hc_current].jump)) _longjmp(hc_scheduler, 1);
}
static void hc_trampoline() {
    for (;;) {
        hc_body();
        hc_fibers[hc_current].finished = true;
        hc_yield();  // resumed for the next block, or by a later launch
    }
}
static inline void __syncthreads() { if (hc_current >= 0) hc_yield(); }
static void hc_resume(unsigned i) {
    hc_fiber& f = hc_fibers[i];
    hc_current = (int)i;
    threadIdx = f.thread;
    if (_setjmp(hc_scheduler)) return;
    if (f.started) _longjmp(f.jump, 1);
    f.started = true;
    f.stack.resize(1 << 16);
    getcontext(&f.context);
    f.context.uc_stack.ss_sp = f.stack.data();
    f.context.uc_stack.ss_size = f.stack.size();
    f.context.uc_link = nullptr;  // never returns: it jumps back with _longjmp
    makecontext(&f.context, hc_trampoline, 0);
    swapcontext(&hc_scheduler_context, &f.context);
}
static void hc_run(const unsigned g[3], const unsigned b[3], bool barriers,
                   const std::function<void()>& body) {
    gridDim = {g[0], g[1], g[2]};
    blockDim = {b[0], b[1], b[2]};
    const unsigned threads = b[0] * b[1] * b[2];
    hc_body = body;
    if (barriers) {
        if (hc_fibers.size() < threads) hc_fibers.resize(threads);
        unsigned t = 0;
        for (unsigned tz = 0; tz < b[2]; ++tz)
        for (unsigned ty = 0; ty < b[1]; ++ty)
        for (unsigned tx = 0; tx < b[0]; ++tx) hc_fibers[t++].thread = {tx, ty, tz};
    }
    for (unsigned bz = 0; bz < g[2]; ++bz)
    for (unsigned by = 0; by < g[1]; ++by)
    for (unsigned bx = 0; bx < g[0]; ++bx) {
        blockIdx = {bx, by, bz};
        if (!barriers) {
            for (unsigned tz = 0; tz < b[2]; ++tz)
            for (unsigned ty = 0; ty < b[1]; ++ty)
            for (unsigned tx = 0; tx < b[0]; ++tx) {
                threadIdx = {tx, ty, tz};
                body();
            }
            continue;
        }
        for (unsigned i = 0; i < threads; ++i) hc_fibers[i].finished = false;
        for (bool live = true; live;) {  // one round: every live thread to its next barrier
            live = false;
            for (unsigned i = 0; i < threads; ++i) {
                if (hc_fibers[i].finished) continue;
                hc_resume(i);
                live = live || !hc_fibers[i].finished;
            }
        }
        hc_current = -1;
    }
}
"""

_KERNEL = re.compile(r'extern\s+"C"\s+__global__\s+void\s+(\w+)\s*\(')
_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
#: numpy dtypes of the C types the kernels take (after the preprocessor: REAL spelled out)
_C_TYPES = {
    "float": np.float32, "double": np.float64, "int": np.int32, "unsigned int": np.uint32,
    "unsigned": np.uint32, "long long": np.int64, "unsigned long long": np.uint64,
    "signed char": np.int8, "char": np.int8, "unsigned char": np.uint8, "short": np.int16,
}
_CTYPES = {
    np.dtype(np.float32): ctypes.c_float, np.dtype(np.float64): ctypes.c_double,
    np.dtype(np.int32): ctypes.c_int32, np.dtype(np.uint32): ctypes.c_uint32,
    np.dtype(np.int64): ctypes.c_int64, np.dtype(np.uint64): ctypes.c_uint64,
    np.dtype(np.int8): ctypes.c_int8, np.dtype(np.uint8): ctypes.c_uint8,
    np.dtype(np.int16): ctypes.c_int16,
}


# ------------------------------------------------------------------ arrays
class HostPointer:
    """Stands in for cupy.cuda.MemoryPointer: an address in a host array."""

    def __init__(self, owner: np.ndarray, offset: int = 0) -> None:
        self.owner, self.offset = owner, offset

    @property
    def ptr(self) -> int:
        return self.owner.ctypes.data + self.offset

    def __add__(self, offset: int) -> HostPointer:
        return HostPointer(self.owner, self.offset + offset)

    def memset_async(self, value: int, size: int, stream=None) -> None:
        ctypes.memset(self.ptr, value, size)

    def copy_from_device_async(self, source: HostPointer, size: int, stream=None) -> None:
        ctypes.memmove(self.ptr, source.ptr, size)

    copy_from_device = copy_from_device_async

    def copy_to_host_async(self, target: int, size: int, stream=None) -> None:
        ctypes.memmove(target, self.ptr, size)


class PinnedHost(np.ndarray):
    """Stands in for cupy.cuda.PinnedMemoryPointer: host bytes with their address (.ptr)."""

    @property
    def ptr(self) -> int:
        return self.ctypes.data


class HostArray(np.ndarray):
    """A NumPy array with CuPy's members that gpu/ uses: .data (a device pointer) and
    .get() (a host copy)."""

    @property
    def data(self) -> HostPointer:  # type: ignore[override]
        return HostPointer(self)

    def get(self, stream=None) -> np.ndarray:
        return np.array(self)


#: bytes of every live array the stand-in allocated, by id (the pool's used_bytes())
_LIVE: dict[int, int] = {}


def _track(array: HostArray) -> HostArray:
    if id(array) not in _LIVE:
        _LIVE[id(array)] = array.nbytes
        weakref.finalize(array, _LIVE.pop, id(array), None)
    return array


def _host(values, dtype=None) -> HostArray:
    return _track(np.array(values, dtype=dtype, copy=True, order="C").view(HostArray))


def _filled(shape, dtype) -> np.ndarray:
    out = np.empty(shape, dtype)
    out.reshape(-1).view(np.uint8).fill(0xFF)
    return out


def _as_host(array) -> HostArray:
    if isinstance(array, HostArray):
        return array
    return _track(np.asarray(array).view(HostArray))


# ------------------------------------------------------------------ kernels
@dataclass(frozen=True)
class Param:
    name: str
    c_type: str  # without qualifiers, e.g. 'float', 'unsigned long long', 'Physics'
    pointer: bool


def _parameters(text: str) -> list[Param]:
    params = []
    for raw in _COMMENT.sub("", text).split(","):
        words = raw.replace("*", " * ").split()
        if not words:
            continue
        name = words[-1]
        pointer = "*" in words
        base = [w for w in words[:-1] if w not in ("const", "__restrict__", "*", "volatile")]
        params.append(Param(name, " ".join(base), pointer))
    return params


def _kernels(code: str) -> dict[str, tuple[list[Param], bool]]:
    """Each kernel's parameters, and whether its body calls __syncthreads."""
    found = {}
    for match in _KERNEL.finditer(code):
        depth, i = 1, match.end()
        while depth:
            depth += {"(": 1, ")": -1}.get(code[i], 0)
            i += 1
        params = _parameters(code[match.end(): i - 1])
        start = code.index("{", i)
        depth, j = 1, start + 1
        while depth:
            depth += {"{": 1, "}": -1}.get(code[j], 0)
            j += 1
        found[match.group(1)] = (params, "__syncthreads" in code[start:j])
    return found


def _launcher(name: str, params: list[Param], barriers: bool) -> str:
    """extern "C" hc_launch_<name>(grid[3], block[3], args): the kernel over the grid, its
    arguments read from `args` as CUDA's own launch reads them (one pointer per parameter)."""
    values = []
    for i, p in enumerate(params):
        c_type = f"{p.c_type}*" if p.pointer else p.c_type
        values.append(f"*({c_type}*)args[{i}]")
    call = f"{name}({', '.join(values)})"
    return (f'extern "C" void hc_launch_{name}(const unsigned* grid, const unsigned* block, '
            f"void** args) {{\n    hc_run(grid, block, {str(barriers).lower()}, "
            f"[&] {{ {call}; }});\n}}\n")


def _cache_dir() -> Path:
    folder = Path(os.environ.get("TWINSPH_HOST_CUDA_CACHE",
                                 Path(tempfile.gettempdir()) / "twinsph-host-cuda"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _preprocess(code: str, defines: list[str]) -> str:
    """The module's source after the preprocessor, so that the kernels' parameter lists
    hold no #if and REAL is spelled out (the sources include no system header)."""
    result = subprocess.run(["g++", "-E", "-P", "-x", "c++", "-std=c++20", *defines, "-"],
                            input=code, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"the preprocessor refused the module:\n{result.stderr[-4000:]}")
    return result.stdout


def _compile(code: str, options: tuple[str, ...]) -> tuple[ctypes.CDLL, dict]:
    defines = [o for o in options if o.startswith("-D")]
    code = _preprocess(code, defines)
    kernels = _kernels(code)
    text = SHIM + code + "\n" + "".join(
        _launcher(name, params, barriers) for name, (params, barriers) in kernels.items())
    flags = ["-std=c++20", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-U_FORTIFY_SOURCE",
             "-w", *defines]
    if os.environ.get("TWINSPH_HOST_CUDA_SANITIZE", "0") == "1":
        # out-of-bounds reads and writes, undefined behaviour: the process must run with
        # libasan preloaded (LD_PRELOAD=$(g++ -print-file-name=libasan.so))
        flags += ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g"]
    digest = hashlib.sha256((text + "\0".join(flags)).encode()).hexdigest()[:20]
    library = _cache_dir() / f"module-{digest}.so"
    if not library.exists():
        source = library.with_suffix(".cpp")
        source.write_text(text)
        partial = library.with_suffix(f".{os.getpid()}.so")
        result = subprocess.run(["g++", *flags, str(source), "-o", str(partial)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"g++ could not compile the module ({' '.join(defines)}):\n"
                               f"{result.stderr[-4000:]}")
        os.replace(partial, library)
    return ctypes.CDLL(str(library)), kernels


class HostKernel:
    """One kernel of a HostModule: called as CuPy's RawKernel, (grid, block, args)."""

    def __init__(self, library: ctypes.CDLL, name: str, params: list[Param]) -> None:
        self.name, self.params = name, params
        self.launch = getattr(library, f"hc_launch_{name}")
        self.launch.restype = None
        self.launch.argtypes = [ctypes.POINTER(ctypes.c_uint)] * 2 + [ctypes.c_void_p]

    def _dtype(self, c_type: str):
        if c_type in _C_TYPES:
            return np.dtype(_C_TYPES[c_type])
        return None  # a struct (Physics, Grid): passed as bytes

    def _argument(self, param: Param, value):
        where = f"{self.name}(): argument {param.name!r}"
        expected = self._dtype(param.c_type)
        if param.pointer:
            if not isinstance(value, np.ndarray):
                raise TypeError(f"{where} is a {param.c_type}* but got {type(value).__name__}")
            if expected is None:
                if value.dtype != np.uint8:
                    raise TypeError(f"{where} is a {param.c_type}* (bytes) but got "
                                    f"{value.dtype}")
            elif value.dtype != expected:
                raise TypeError(f"{where} is a {param.c_type}* ({expected}) but got an "
                                f"array of {value.dtype}")
            if not value.flags.c_contiguous:
                raise TypeError(f"{where} is not C-contiguous")
            return ctypes.c_void_p(value.ctypes.data)
        if isinstance(value, np.ndarray) and value.ndim > 0:
            raise TypeError(f"{where} is a {param.c_type} but got an array")
        if isinstance(value, np.generic):
            if value.dtype != expected:
                raise TypeError(f"{where} is a {param.c_type} ({expected}) but got "
                                f"{value.dtype}")
            return _CTYPES[expected](value.item())
        # Python scalars: CuPy passes a float as double and an int as a 64-bit integer
        if isinstance(value, float) and expected == np.float64:
            return ctypes.c_double(value)
        if isinstance(value, (bool, int)) and expected == np.int64:
            return ctypes.c_int64(int(value))
        raise TypeError(f"{where} is a {param.c_type} ({expected}) but got "
                        f"{type(value).__name__} {value!r}: CuPy would pass it with another "
                        "width")

    def __call__(self, grid, block, args, **kwargs) -> None:
        if len(args) != len(self.params):
            raise TypeError(f"{self.name}() takes {len(self.params)} arguments, got {len(args)}")
        holders = [self._argument(p, v) for p, v in zip(self.params, args, strict=True)]
        pointers = (ctypes.c_void_p * max(1, len(holders)))(
            *[ctypes.addressof(h) for h in holders])

        def dims(value):
            value = (value,) if isinstance(value, int) else tuple(value)
            value = tuple(int(v) for v in value) + (1,) * (3 - len(value))
            return (ctypes.c_uint * 3)(*value)

        self.launch(dims(grid), dims(block), ctypes.cast(pointers, ctypes.c_void_p))


class HostModule:
    """Stands in for cupy.RawModule(code=..., options=...)."""

    def __init__(self, code: str, options: tuple[str, ...] = (), **kwargs) -> None:
        self.library, self.kernels = _compile(code, tuple(options))

    def get_function(self, name: str) -> HostKernel:
        if name not in self.kernels:
            raise AttributeError(f"the module has no kernel {name!r}")
        return HostKernel(self.library, name, self.kernels[name][0])


# ------------------------------------------------------------------ the rest of cupy.cuda
class _Event:
    def __init__(self, *args, **kwargs) -> None:
        self.time = None

    def record(self, stream=None) -> None:
        self.time = time.perf_counter()

    def synchronize(self) -> None:
        pass


class _Stream:
    null = None

    def __init__(self, *args, **kwargs) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def synchronize(self) -> None:
        pass

    def begin_capture(self, *args, **kwargs):
        raise RuntimeError("CUDA graphs are not emulated on the host")


class _Device:
    def __init__(self, device_id: int = 0) -> None:
        self.id = device_id

    def synchronize(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


class _Pool:
    """The device memory pool: the live arrays the stand-in allocated (there is no cache)."""

    def used_bytes(self) -> int:
        return sum(_LIVE.values())

    def total_bytes(self) -> int:
        return self.used_bytes()

    def free_all_blocks(self) -> None:
        pass

    def malloc(self, size: int):
        raise RuntimeError("the host emulation has no device allocator")


def _memory_info() -> tuple[int, int]:
    pages, size = os.sysconf("SC_AVPHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    total = os.sysconf("SC_PHYS_PAGES") * size
    return pages * size, total


def make_module() -> types.ModuleType:
    """A `cupy` module made of NumPy and g++."""
    cp = types.ModuleType("cupy")
    cp.__version__ = "host-emulation"
    cp.ndarray = HostArray
    for name in ("int8", "int16", "int32", "int64", "uint8", "uint32", "uint64", "float32",
                 "float64", "bool_", "inf", "nan", "newaxis"):
        setattr(cp, name, getattr(np, name))

    def wrap(function):
        def wrapped(*args, **kwargs):
            return _as_host(function(*args, **kwargs))
        wrapped.__name__ = function.__name__
        return wrapped

    def asarray(values, dtype=None, order=None):
        if isinstance(values, HostArray) and (dtype is None or values.dtype == dtype):
            return values
        return _host(values, dtype)

    cp.asarray = asarray
    cp.array = lambda values, dtype=None, copy=True, order=None: _host(values, dtype)
    cp.asnumpy = lambda values: np.array(values)
    for name in ("ones", "full", "arange", "zeros_like", "empty_like",
                 "ones_like", "full_like", "where", "cumsum", "flatnonzero", "concatenate",
                 "stack", "argsort", "sort", "linspace", "abs", "sqrt", "maximum",
                 "minimum", "isfinite", "isnan", "unique", "nonzero", "count_nonzero",
                 "argmax", "argmin"):
        setattr(cp, name, wrap(getattr(np, name)))
    cp.zeros = wrap(lambda shape, dtype=float, order="C": np.zeros(shape, dtype))
    # every byte 0xFF (NaN, -1): a kernel that reads what nothing wrote shows it, the same
    # way in every run
    cp.empty = wrap(lambda shape, dtype=float, order="C": _filled(shape, dtype))
    cp.empty_like = wrap(lambda a, dtype=None: _filled(a.shape, dtype or a.dtype))
    cp.RawModule = HostModule
    cp.get_default_memory_pool = lambda: _POOL
    cp.get_default_pinned_memory_pool = lambda: _POOL

    cuda = types.ModuleType("cupy.cuda")
    runtime = types.ModuleType("cupy.cuda.runtime")
    runtime.getDeviceCount = lambda: 1
    runtime.getDeviceProperties = lambda device_id=0: {
        "name": DEVICE_NAME.encode(), "totalGlobalMem": _memory_info()[1],
        "multiProcessorCount": os.cpu_count() or 1, "major": 0, "minor": 0}
    runtime.memGetInfo = _memory_info
    runtime.runtimeGetVersion = lambda: 0
    runtime.driverGetVersion = lambda: 0
    runtime.deviceSynchronize = lambda: None
    cuda.runtime = runtime
    cuda.Event = _Event
    cuda.Stream = _Stream
    cuda.Device = _Device
    cuda.get_elapsed_time = lambda start, end: (end.time - start.time) * 1e3
    cuda.set_allocator = lambda allocator=None: None
    cuda.get_current_stream = lambda: _Stream()
    cuda.MemoryPointer = HostPointer
    cuda.alloc_pinned_memory = lambda size: np.zeros(size, np.uint8).view(PinnedHost)
    cp.cuda = cuda
    return cp


_POOL = _Pool()


def install() -> types.ModuleType:
    """Put the stand-in in sys.modules as `cupy` (before anything imports the real one)."""
    module = make_module()
    sys.modules["cupy"] = module
    sys.modules["cupy.cuda"] = module.cuda
    sys.modules["cupy.cuda.runtime"] = module.cuda.runtime
    return module


def main(argv: list[str]) -> int:
    """`python tests/host_cuda.py -m MODULE ARGS...`: run a module (a benchmark, say) with
    the stand-in installed, to see that its GPU path runs before a device call."""
    import runpy

    if len(argv) < 2 or argv[0] != "-m":
        print(main.__doc__, file=sys.stderr)
        return 2
    install()
    sys.argv = argv[1:]
    sys.path.insert(0, os.getcwd())  # as `python -m` does: the benchmarks package, say
    runpy.run_module(argv[1], run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
