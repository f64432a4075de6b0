"""Backend choice: 'reference' (Numba, serial, float64: the oracle), 'parallel' (the
reference's stages on every CPU core, same results to the bit), 'gpu' (CuPy), or 'auto'
(the GPU when CuPy sees one, else 'parallel'; the default)."""

from __future__ import annotations

BACKENDS = ("auto", "reference", "parallel", "gpu")


def gpu_available() -> tuple[bool, str]:
    """(True, device name) when CuPy imports and sees a CUDA device, else (False, reason)."""
    try:
        import cupy
    except Exception as error:  # ImportError, or a CUDA library that fails to load
        return False, f"CuPy is not importable ({type(error).__name__}: {error})"
    try:
        count = cupy.cuda.runtime.getDeviceCount()
    except Exception as error:
        return False, f"CuPy sees no CUDA device ({type(error).__name__}: {error})"
    if count < 1:
        return False, "CuPy sees no CUDA device"
    props = cupy.cuda.runtime.getDeviceProperties(0)
    name = props["name"]
    return True, name.decode() if isinstance(name, bytes) else str(name)


def resolve_backend(name: str) -> tuple[str, str]:
    """The backend that will run and why: ('gpu' | 'reference' | 'parallel', reason). 'auto'
    takes the GPU where CuPy sees a device, else 'parallel' (bit-identical to 'reference')."""
    if name not in BACKENDS:
        raise ValueError(f"backend={name!r} is not valid: expected one of {BACKENDS}")
    from .ranks.world import world_size

    if world_size() > 1 and name in ("auto", "reference", "parallel"):
        name = "parallel" if name == "auto" else name
        return name, f"asked for; one slab of the domain on each of {world_size()} MPI ranks"
    if name == "reference":
        return "reference", "asked for"
    if name == "parallel":
        import numba

        return "parallel", f"asked for; {numba.get_num_threads()} threads"
    ok, detail = gpu_available()
    if name == "gpu":
        if not ok:
            raise ValueError(f"backend='gpu' is not available: {detail}")
        return "gpu", f"asked for; device {detail}"
    if ok:
        return "gpu", f"auto: CuPy sees {detail}"
    import numba

    return "parallel", f"auto: no GPU ({detail}); {numba.get_num_threads()} CPU threads"


def make_backend(name: str, particles, bodies, params, plan, domain, precision=None,
                 cuda_graphs: bool = False):
    """The backend `name` for these particles (`cuda_graphs`: the GPU's step graphs); under
    `mpiexec` with several ranks, the CPU backends' slab of the domain (twinsph/ranks)."""
    from .ranks.world import world_size

    if world_size() > 1:
        return _rank_backend(name, particles, bodies, params, plan, domain, precision)
    if name == "gpu":
        from twinsph.gpu.backend import GpuBackend

        return GpuBackend(particles, bodies, params, plan, domain, precision, cuda_graphs)
    if name == "parallel":
        from twinsph.cpu.backend import ParallelBackend

        return ParallelBackend(particles, bodies, params, plan, domain, precision)
    from twinsph.reference.backend import ReferenceBackend

    return ReferenceBackend(particles, bodies, params, plan, domain, precision)


def _rank_backend(name, particles, bodies, params, plan, domain, precision):
    """The rank backend (twinsph/ranks/backend.py) for 'parallel' (the cores a rank gets:
    Numba's threads over the ranks) or 'reference' (one thread a rank)."""
    import numba

    from .ranks.backend import RankBackend
    from .ranks.world import communicator

    comm = communicator()
    if name == "gpu":
        raise ValueError(f"backend='gpu' under {comm.size} MPI ranks is not supported yet "
                         "(docs/steps/12-ranks.md): use --backend parallel or reference")
    threads = 1 if name == "reference" else max(1, numba.get_num_threads() // comm.size)
    return RankBackend(particles, bodies, params, plan, domain, precision, comm=comm,
                       name=name, threads=threads)
