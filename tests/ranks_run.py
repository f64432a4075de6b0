"""Run a case for some steps under mpiexec (or on one process) and save its state.

python tests/ranks_run.py OUT.npz CASE STEPS [name=value ...]: the scene `cases.get(CASE,
2, **values)` on the backend TWINSPH_RANKS_BACKEND (default 'parallel'), STEPS steps, then
rank 0 writes the state, the last rates and the decomposition (tests/test_ranks.py).
"""

import json
import sys

import numpy as np

import twinsph
from twinsph import cases


def value_of(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main(out: str, case: str, steps: str, *assignments: str) -> None:
    import os

    given = dict(a.split("=", 1) for a in assignments)
    scene = cases.get(case, 2, **{k: value_of(v) for k, v in given.items()})
    sim = twinsph.Simulation(scene, backend=os.environ.get("TWINSPH_RANKS_BACKEND",
                                                           "parallel"))
    for _ in range(int(steps)):
        sim.step()
        sim._check()
    particles, _ = sim.backend.state()
    rates = sim.backend.derivatives()
    decomposition = (sim.backend.decomposition() if hasattr(sim.backend, "decomposition")
                     else {})
    if getattr(sim.backend, "comm", None) is None or sim.backend.comm.rank == 0:
        np.savez(out, x=particles.x, v=particles.v, rho=particles.rho, p=particles.p,
                 t=sim._clock, dt=sim._dt, builds=sim.backend.table_builds,
                 decomposition=json.dumps(decomposition), **rates)


if __name__ == "__main__":
    main(*sys.argv[1:])
