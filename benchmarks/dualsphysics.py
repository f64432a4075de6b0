"""Against DualSPHysics's own dam breaks (issue 6's targets), on the GPU.

    python -m benchmarks.dualsphysics [--dims 2 3] [--integrators verlet verlet-dualsphysics]
        [--boundaries adami dbc repulsive] [--cells-per-support 1 2] [--table-skins 0 0.2]
        [--developed 0.3] [--whole-run 0.3] [--delta-lagged]

DualSPHysics v5.4 on an H200, float32, CFL 0.2, delta-SPH 0.1, one force evaluation per
step (issue 6): 2D, 505,001 particles (500,000 fluid), Wendland, h/dp = 1.414, c0 = 88.5 m/s:
0.690 ms per step, 1.37 ns per particle-step, 110 s of wall time per simulated second; 3D,
1,036,764 particles (882,524 fluid), cubic spline, h/dp = 1.732, c0 = 34.1 m/s: 4.31 ms,
4.16 ns, 106 s. Its time per simulated second is its step time over its dt, and dt = CFL
h / c0 for a still start, so the scenes here take its c0, kernel, h/dp and a particle
spacing that gives the same dt: 110 s at 0.690 ms is 6.27 us a step, so h = 2.77 mm and
dp = 1.96 mm (2D); 106 s at 4.31 ms is 40.7 us, h = 6.9 mm, dp = 4.0 mm (3D). The 2D scene is
the dam break of twinsph.cases with a 1 m column at dp = 2 mm (500,000 fluid particles), the
3D one a 0.3 m column at 4 mm (843,750 fluid). Both integrators run: 'verlet' (ours,
kick-drift-kick, three neighbour passes) and 'verlet-dualsphysics' (DualSPHysics's own
scheme, one pass), with the default walls (the generalised wall of Adami et al. 2012) and,
with `--boundaries`, with dynamic boundary particles ('dbc', DualSPHysics's walls: the same
layers a support deep, without the extrapolated pressure) or the poster's repulsive walls
(one layer); with
`--cells-per-support 1 2`, on cells of 2h and of h (DualSPHysics's two cell modes); with
`--table-skins`, with tables kept while no particle has moved half the skin (twinsph/grid.py),
timed after `--developed` simulated seconds of flow, when the surge runs fast and the table
is rebuilt most often (the builds per timed step are recorded). Each is timed as
benchmarks/timing.py times a step (CUDA events, median of batches after warm-up), with its
per-stage split; wall time per simulated second is the step time over the mean dt of the
timed steps. Writes benchmarks/results/dualsphysics-<card>.json.
"""

from __future__ import annotations

import argparse

from twinsph import cases
from twinsph.parameters import BOUNDARIES, DEFAULT_BOUNDARY

from .record import run_record, write_record
from .timing import build, synchronize, time_steps

#: DualSPHysics v5.4 on an H200 (issue 6): its figures, and the scene that matches each.
DUALSPHYSICS = {
    2: {"particles": 505_001, "fluid": 500_000, "ms_per_step": 0.690, "ns_per_particle_step": 1.37,
        "wall_s_per_simulated_s": 110.0, "kernel": "wendland", "h_over_dx": 1.414, "c0": 88.5},
    3: {"particles": 1_036_764, "fluid": 882_524, "ms_per_step": 4.31, "ns_per_particle_step": 4.16,
        "wall_s_per_simulated_s": 106.0, "kernel": "cubic", "h_over_dx": 1.732, "c0": 34.1},
}
SCENES = {2: {"column_width": 1.0, "dx": 0.002}, 3: {"column_width": 0.3, "dx": 0.004}}
#: Issue 6's target: at most half of DualSPHysics's figures.
TARGET_SHARE = 0.5


def scene_for(dim: int, integrator: str, boundary: str = DEFAULT_BOUNDARY,
              cells_per_support: int = 1, table_skin: float = 0.0, delta_lagged: bool = False):
    ref = DUALSPHYSICS[dim]
    return cases.get("dam-break", dim, **SCENES[dim], kernel=ref["kernel"],
                     h_over_dx=ref["h_over_dx"], c0=ref["c0"], integrator=integrator,
                     boundary=boundary, cells_per_support=cells_per_support,
                     table_skin=table_skin, delta_lagged=delta_lagged)


def measure(dim: int, integrator: str, precision: str, min_time: float,
            boundary: str = DEFAULT_BOUNDARY, cells_per_support: int = 1,
            table_skin: float = 0.0, developed: float = 0.0, delta_lagged: bool = False) -> dict:
    """One scene timed (benchmarks/timing.py) after `developed` simulated seconds of flow
    (the table skin keeps the table for fewer steps where the flow is fast; from t = 0 the
    still column would flatter it). `delta_lagged`: the density diffusion from rho^{n-1},
    without which the float32 one-pass 2D dam break stops near t = 0.07 s (the leapfrog's
    computational mode; docs/decisions.md, *The one-pass float32 fault and delta_lagged*)."""
    sim = build(scene_for(dim, integrator, boundary, cells_per_support, table_skin,
                          delta_lagged), "gpu", precision)
    if developed > 0:
        sim.run(developed, progress=False)
    sim._read_clock()
    t0, steps0, builds0 = sim.t, sim.steps, sim.backend.table_builds
    redos0 = sim.backend.table_redos
    timing = time_steps(sim, min_time=min_time)
    sim._read_clock()
    steps = sim.steps - steps0
    mean_dt = (sim.t - t0) / steps
    n = sim.particle_counts["total"]
    ref = DUALSPHYSICS[dim]
    row = {"dim": dim, "integrator": integrator, "boundary": boundary,
           "cells_per_support": cells_per_support, "table_skin_h": table_skin,
           "delta_lagged": delta_lagged,
           "timed_from_t_s": t0, "table_builds_per_step": (sim.backend.table_builds
                                                           - builds0) / steps,
           "table_redos_per_step": (sim.backend.table_redos - redos0) / steps,
           "precision": precision, "n_particles": n,
           "n_fluid": sim.particle_counts["fluid"], "mean_dt_s": mean_dt,
           "ns_per_particle_step": timing["seconds_per_step"] / n * 1e9,
           "ns_per_fluid_particle_step": (timing["seconds_per_step"]
                                          / sim.particle_counts["fluid"] * 1e9),
           "wall_s_per_simulated_s": timing["seconds_per_step"] / mean_dt, **timing}
    row["share_of_dualsphysics_ns"] = row["ns_per_particle_step"] / ref["ns_per_particle_step"]
    row["share_of_dualsphysics_per_simulated_s"] = (row["wall_s_per_simulated_s"]
                                                    / ref["wall_s_per_simulated_s"])
    row["meets_target"] = (row["share_of_dualsphysics_ns"] <= TARGET_SHARE
                           and row["share_of_dualsphysics_per_simulated_s"] <= TARGET_SHARE)
    return row


def whole_run(dim: int, integrator: str, precision: str, t_end: float,
              boundary: str = DEFAULT_BOUNDARY, cells_per_support: int = 1,
              table_skin: float = 0.0, delta_lagged: bool = False) -> dict:
    """Wall time of a whole run from t = 0 to t_end as the driver runs it (its read
    interval, no stage timers), over the simulated time: DualSPHysics's figure is a whole
    run's too. The still start, the collapse and the surge all count."""
    import time

    sim = build(scene_for(dim, integrator, boundary, cells_per_support, table_skin,
                          delta_lagged), "gpu", precision)
    steps0, builds0 = sim.steps, sim.backend.table_builds
    start = time.perf_counter()
    sim.run(t_end, progress=False)
    synchronize(sim)
    wall = time.perf_counter() - start
    steps = sim.steps - steps0
    n = sim.particle_counts["total"]
    return {"dim": dim, "integrator": integrator, "boundary": boundary,
            "cells_per_support": cells_per_support, "table_skin_h": table_skin,
            "delta_lagged": delta_lagged, "precision": precision, "n_particles": n,
            "whole_run_to_s": sim.t, "steps": steps, "wall_s": wall,
            "table_builds_per_step": (sim.backend.table_builds - builds0) / steps,
            "table_redos_per_step": sim.backend.table_redos / steps,
            "mean_dt_s": sim.t / steps, "seconds_per_step": wall / steps,
            "ns_per_particle_step": wall / steps / n * 1e9,
            "wall_s_per_simulated_s": wall / sim.t}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dims", type=int, nargs="*", choices=(2, 3), default=[2, 3])
    parser.add_argument("--integrators", nargs="*", default=["verlet", "verlet-dualsphysics"])
    parser.add_argument("--boundaries", nargs="*", choices=BOUNDARIES,
                        default=[DEFAULT_BOUNDARY])
    parser.add_argument("--cells-per-support", type=int, nargs="*", choices=(1, 2, 3),
                        default=[1])
    parser.add_argument("--table-skins", type=float, nargs="*", default=[0.0],
                        help="table_skin values [h] (twinsph/grid.py)")
    parser.add_argument("--developed", type=float, default=0.0,
                        help="simulated seconds run before the timing [s]")
    parser.add_argument("--whole-run", type=float, default=0.0,
                        help="instead of timing steps, time whole runs from t = 0 to this [s]")
    parser.add_argument("--delta-lagged", action="store_true",
                        help="the density diffusion from rho^{n-1} (scene delta_lagged)")
    parser.add_argument("--precision", default="float32")
    parser.add_argument("--min-time", type=float, default=1.0)
    parser.add_argument("--out", default=None, help="JSON file or folder")
    parser.add_argument("--commit", default=None)
    args = parser.parse_args(argv)
    from twinsph.backends import gpu_available

    ok, detail = gpu_available()
    if not ok:
        parser.error(f"needs a CUDA device: {detail}")
    record = run_record("dualsphysics", args.commit)
    record.update(dualsphysics=DUALSPHYSICS, scenes=SCENES, target_share=TARGET_SHARE, rows=[])
    runs = [(dim, integrator, boundary, cells, skin) for dim in args.dims
            for boundary in args.boundaries for integrator in args.integrators
            for cells in args.cells_per_support for skin in args.table_skins]
    for dim, integrator, boundary, cells, skin in runs:
        if args.whole_run > 0:
            row = whole_run(dim, integrator, args.precision, args.whole_run, boundary, cells,
                            skin, args.delta_lagged)
            record["rows"].append(row)
            print(f"{dim}D {integrator:>19} {boundary:>9} cells 2h/{cells} skin {skin:g} h "
                  f"whole run to t = {row['whole_run_to_s']:.3g} s: {row['steps']} steps, "
                  f"{row['wall_s']:.1f} s, {row['ns_per_particle_step']:.2f} ns per "
                  f"particle-step, {row['wall_s_per_simulated_s']:.1f} s per simulated s, "
                  f"{row['table_builds_per_step']:.2f} builds and "
                  f"{row['table_redos_per_step']:.3f} redone a step", flush=True)
            continue
        row = measure(dim, integrator, args.precision, args.min_time, boundary, cells, skin,
                      args.developed, args.delta_lagged)
        record["rows"].append(row)
        ref = DUALSPHYSICS[dim]
        print(f"{dim}D {integrator:>19} {boundary:>9} cells 2h/{cells} skin {skin:g} h "
              f"(t {row['timed_from_t_s']:.3g} s, {row['table_builds_per_step']:.2f} builds "
              f"and {row['table_redos_per_step']:.3f} redone a step) "
              f"N={row['n_particles']:>9} "
              f"{row['seconds_per_step'] * 1e3:7.3f} ms/step "
              f"{row['ns_per_particle_step']:6.2f} ns "
              f"({row['ns_per_fluid_particle_step']:.2f} a fluid particle) "
              f"(DualSPHysics {ref['ns_per_particle_step']}) "
              f"{row['wall_s_per_simulated_s']:7.1f} s/simulated s (DualSPHysics "
              f"{ref['wall_s_per_simulated_s']}), dt {row['mean_dt_s'] * 1e6:.2f} us, "
              "stages " + ", ".join(f"{k} {v * 1e3:.3f}" for k, v in
                                    row["stage_seconds_per_step"].items() if v > 0)
              + " ms", flush=True)
    print(f"wrote {write_record(record, args.out, 'dualsphysics')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
