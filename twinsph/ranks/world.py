"""The MPI world: its size from the launcher's environment, the communicator, the abort.

The size is read from the variables a launcher sets (MPICH's hydra: PMI_SIZE; Open MPI:
OMPI_COMM_WORLD_SIZE), so that a run on one process never imports mpi4py.
"""

from __future__ import annotations

import os
import sys

#: The launchers' variables holding the number of ranks (MPICH/hydra, Open MPI, Slurm).
SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE")


def world_size() -> int:
    """How many ranks `mpiexec` started (1 outside mpiexec), from the environment."""
    for name in SIZE_VARIABLES:
        value = os.environ.get(name)
        if value is not None and value.isdigit() and int(value) > 0:
            return int(value)
    return 1


def communicator():
    """MPI.COMM_WORLD (mpi4py; the optional extra `twinsph[mpi]`)."""
    try:
        from mpi4py import MPI
    except ImportError as error:
        raise ValueError(f"this process was started by mpiexec with {world_size()} ranks, but "
                         f"mpi4py is not importable ({error}): pip install 'twinsph[mpi]'"
                         ) from error
    return MPI.COMM_WORLD


def stop_every_rank_on_error() -> None:
    """An uncaught exception on any rank prints one line naming the rank and aborts the
    whole job (MPI_Abort), so that no other rank waits for ever in a collective."""
    comm = communicator()
    previous = sys.excepthook

    def abort(kind, error, trace):
        previous(kind, error, trace)
        print(f"twinsph: rank {comm.rank} of {comm.size} failed ({kind.__name__}: {error}); "
              "stopping every rank", file=sys.__stderr__, flush=True)
        comm.Abort(1)

    sys.excepthook = abort


#: The launchers' variables holding this process's rank.
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK")


def world_rank() -> int:
    """This process's rank (0 outside mpiexec), from the environment."""
    for name in RANK_VARIABLES:
        value = os.environ.get(name)
        if value is not None and value.isdigit():
            return int(value)
    return 0


def on_every_rank(handle, args, agreed: tuple[int, ...] = (0,)) -> int:
    """handle(args) on this rank, the command line's way (twinsph/cli.py): rank 0 prints
    what a one-process run prints; the others print nothing and run without a progress bar.

    An exit code in `agreed` is one every rank reaches together (success; a fault, which
    every rank learns from the same collective at the same step, rank 0's line naming the
    rank that found it): the ranks then leave together. Any other (a refusal, an exception
    on one rank) stops every rank at once (MPI_Abort with that code), the rank naming
    itself, so that none waits for ever in a collective for a rank that has left.
    """
    import io

    comm = communicator()
    stop_every_rank_on_error()
    said = io.StringIO()
    if comm.rank != 0:
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (for the life of the process)
        sys.stderr = said
        if hasattr(args, "no_progress"):
            args.no_progress = True
    code = handle(args)
    if code not in agreed:
        last = said.getvalue().strip().splitlines()[-1:] or ["(see rank 0)"]
        if comm.rank != 0:
            print(f"twinsph: rank {comm.rank} of {comm.size} stopped with exit code {code}: "
                  f"{last[0]}", file=sys.__stderr__, flush=True)
        sys.stderr.flush()
        sys.__stdout__.flush()
        comm.Abort(code)
    comm.Barrier()
    return code
