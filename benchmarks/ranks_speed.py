"""CPU speed-up of several MPI ranks over one (twinsph/ranks): a 2D dam break of ~1e5
fluid particles, one thread a rank, runs interleaved (1 rank, R ranks, 1 rank, ...).

    python -m benchmarks.ranks_speed [--ranks 2] [--size 1e5] [--steps 30] [--repeats 5]
                                     [--integrator verlet] [--skin 0] [--note TEXT]
                                     [--out FILE]

Each run is its own `mpiexec -n R` job (R = 1: the plain 'parallel' backend on one thread,
no decomposition) of this module's --worker, which builds the scene, takes 3 warm-up steps
(Numba's stages from its cache), then times --steps steps between barriers and rank 0
prints its figures as JSON. The record keeps every run's wall time per step, the machine's
load average before it (the dev machine is shared), each rank's CPU time per step (MPICH
polls while it waits, so the CPU time holds the waits too), the medians and their ratio, and
whether the R-rank run ended with the one-rank positions to the bit.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .record import run_record, write_record
from .reference_speed import dam_break_dx


def worker(size: float, steps: int, integrator: str, positions: str | None,
           skin: float = 0.0) -> None:
    """One timed run on this job's ranks; rank 0 prints a JSON line."""
    import twinsph
    from twinsph import cases

    scene = cases.get("dam-break", dim=2, dx=dam_break_dx(size, 2), integrator=integrator,
                      table_skin=skin)
    sim = twinsph.Simulation(scene, backend="parallel")
    comm = getattr(sim.backend, "comm", None)
    for _ in range(3):  # warm-up
        sim.step()
    if comm is not None:
        comm.Barrier()
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(steps):
        sim.step()
        sim._check()
    cpu = (time.process_time() - cpu_start) / steps  # this rank's CPU, MPI's polling in it
    if comm is not None:
        comm.Barrier()
    seconds = (time.perf_counter() - start) / steps
    cpu_per_rank = comm.allgather(cpu) if comm is not None else [cpu]
    decomposition = sim.backend.decomposition() if comm is not None else None
    x = sim.backend.state()[0].x
    if comm is None or comm.rank == 0:
        if positions:
            np.save(positions, x)
        print(json.dumps({"s_per_step": seconds, "cpu_s_per_step_per_rank": cpu_per_rank,
                          "particles": sim.particle_counts["total"],
                          "fluid": sim.particle_counts["fluid"], "device": sim.backend.device,
                          "decomposition": decomposition}), flush=True)


def one_run(ranks: int, args, positions: Path) -> dict:
    mpiexec = Path(sys.executable).parent / "mpiexec"
    command = [str(mpiexec), "-n", str(ranks), sys.executable, "-m", "benchmarks.ranks_speed",
               "--worker", "--size", str(args.size), "--steps", str(args.steps),
               "--integrator", args.integrator, "--positions", str(positions),
               "--skin", str(args.skin)]
    load = os.getloadavg()
    done = subprocess.run(command, capture_output=True, text=True, check=True,
                          env=os.environ | {"NUMBA_NUM_THREADS": "1"})
    row = json.loads(done.stdout.strip().splitlines()[-1])
    return row | {"ranks": ranks, "load_average_before": load}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--size", type=float, default=1e5, help="fluid particles (about)")
    parser.add_argument("--steps", type=int, default=30, help="timed steps per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs of each rank count")
    parser.add_argument("--integrator", default="verlet")
    parser.add_argument("--skin", type=float, default=0.0, help="table_skin [h]")
    parser.add_argument("--note", default="", help="what the record should say (the load)")
    parser.add_argument("--out", default=None)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--positions", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.size, args.steps, args.integrator, args.positions, args.skin)
        return 0
    rows = []
    scratch = Path(os.environ.get("TMPDIR", "/tmp"))
    for repeat in range(args.repeats):
        for ranks in (1, args.ranks):
            row = one_run(ranks, args, scratch / f"ranks_speed-{ranks}.npy")
            rows.append(row)
            print(f"run {repeat + 1}, {ranks} rank(s): {row['s_per_step'] * 1e3:8.1f} ms/step "
                  f"(load {row['load_average_before'][0]:.2f})", flush=True)
    one = statistics.median(r["s_per_step"] for r in rows if r["ranks"] == 1)
    many = statistics.median(r["s_per_step"] for r in rows if r["ranks"] == args.ranks)
    same = bool(np.array_equal(np.load(scratch / "ranks_speed-1.npy"),
                               np.load(scratch / f"ranks_speed-{args.ranks}.npy")))
    n = rows[0]["particles"]
    record = run_record("ranks_speed", with_card=False)
    record.update({
        "case": "dam-break 2D", "dx": dam_break_dx(args.size, 2), "particles": n,
        "integrator": args.integrator, "table_skin": args.skin, "note": args.note,
        "threads_per_rank": 1, "cores": os.cpu_count(),
        "median_s_per_step": {"1": one, str(args.ranks): many},
        "ns_per_particle_step": {"1": 1e9 * one / n, str(args.ranks): 1e9 * many / n},
        "speedup": one / many, "target_speedup": 1.7 if args.ranks == 2 else None,
        "same_positions_as_one_rank": same, "runs": rows,
    })
    print(f"{args.ranks} ranks: {one / many:.2f}x one rank (medians {one * 1e3:.1f} and "
          f"{many * 1e3:.1f} ms/step, {n} particles); identical: {same}")
    skin = f"-skin{args.skin:g}" if args.skin else ""
    out = write_record(record, args.out, f"ranks_speed-2d-{args.ranks}{skin}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
