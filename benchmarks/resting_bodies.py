"""Bodies that sink come to rest on the floor; a light one placed on the floor rises.

    python -m benchmarks.resting_bodies [--dim 2 3] [--dx 0.025] [--densities 2000 10000 800]
        [--t-end 2.5] [--backend parallel|reference|gpu] [--precision P] [--out FILE]

A tank 1 m wide (in 3D 1 x 0.6 m across), 0.4 m of still water (hydrostatic start) and one
square block 0.1 m a side (a cube in 3D), with the default walls and bodies (boundary
'adami', its contact springs between body and wall particles; docs/theory.md section 13.4).
A block denser than water is released with its centre 0.3 m up and sinks; at t_end it must
rest on the floor: its vertical speed small (the contact springs are normal to the floor,
so a block the sloshing water pushes may slide), no body particle below the floor's face, and
the gap between its bottom and the face within dx of the springs' resting gap
(`twinsph.parameters.contact_resting_gap`). A block lighter than water is placed on the floor
at the resting gap (one layer of water under it) and must rise: at t_end its centre is
reported with the height at which it floats. Every 0.05 s the centre's height is sampled.
Writes benchmarks/results/resting_bodies-<machine>.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import twinsph
from twinsph.parameters import contact_resting_gap
from twinsph.particles import BODY
from twinsph.scene import Scene

from .record import run_record, write_record

DEPTH = 0.4  # still water [m]
SIDE = 0.1  # the block's side [m]
WIDTH_3D = (1.0, 0.6)  # the tank across in 3D: x, z [m]
RELEASE_HEIGHT = 0.3  # a sinking block's centre at t = 0 [m]
SETTLED_SPEED = 0.02  # [m/s]: a block moving up or down slower than this at t_end is at rest


def scene(dim: int, dx: float, density: float) -> Scene:
    """The tank, the water and the block: above the floor if it sinks, on it if it floats."""
    out = Scene(dim, dx)
    if dim == 2:
        out.add_tank((0.0, 0.0), (1.0, 1.0))
        out.add_fluid_box((0.0, 0.0), (1.0, DEPTH), hydrostatic=True)
    else:
        out.add_tank((0.0, 0.0, 0.0), (WIDTH_3D[0], 1.0, WIDTH_3D[1]))
        out.add_fluid_box((0.0, 0.0, 0.0), (WIDTH_3D[0], DEPTH, WIDTH_3D[1]), hydrostatic=True)
    y = RELEASE_HEIGHT if density > 1000.0 else 0.5 * SIDE + contact_resting_gap(out.resolve())
    if dim == 2:
        out.add_body("rectangle", (0.5, y), (SIDE, SIDE), density=density)
    else:
        out.add_body("box", (0.5 * WIDTH_3D[0], y, 0.5 * WIDTH_3D[1]), (SIDE,) * 3,
                     density=density)
    return out


def floating_height(dim: int, density: float) -> float:
    """A light block's centre afloat [m]: the level risen by the displaced volume, less the
    draught, plus half the side."""
    draught = density / 1000.0 * SIDE
    area = 1.0 if dim == 2 else WIDTH_3D[0] * WIDTH_3D[1]
    displaced = SIDE ** (dim - 1) * draught
    return DEPTH + displaced / area - draught + 0.5 * SIDE


def run(dim: int, dx: float, density: float, t_end: float, backend: str, precision) -> dict:
    built = scene(dim, dx, density)
    sim = twinsph.Simulation(built, backend=backend, precision=precision)
    start = time.perf_counter()
    times, heights = [], []
    while sim.t < t_end - 1e-9:
        sim.run(min(sim.t + 0.05, t_end), progress=False)
        bodies = sim.backend.bodies_state()
        times.append(sim.t)
        heights.append(float(bodies.center[0, 1]))
    particles, bodies = sim.backend.state()
    body_y = np.asarray(particles.x)[np.asarray(particles.kind) == BODY, 1]
    row = {"dim": dim, "dx": dx, "density": density, "backend": backend,
           "precision": sim.backend.precision, "t_end": sim.t,
           "particles": sim.particle_counts["total"], "times": times, "heights": heights,
           "speed": float(np.linalg.norm(bodies.velocity[0])),
           "vertical_speed": float(abs(bodies.velocity[0][1])),
           "wall_time": time.perf_counter() - start}
    if density > 1000.0:
        gap = contact_resting_gap(built.resolve())
        bottom = float(bodies.center[0, 1]) - 0.5 * SIDE
        row.update(sinks=True, resting_gap=gap, bottom=bottom,
                   gap_error_dx=(bottom - gap) / dx, lowest_particle=float(body_y.min()),
                   at_rest=bool(row["vertical_speed"] < SETTLED_SPEED and abs(bottom - gap) < dx
                                and body_y.min() > 0.0))
        print(f"{dim}D dx={dx:g} density {density:g}: bottom {bottom:.4f} m "
              f"({row['gap_error_dx']:+.2f} dx from the resting gap {gap:.4f} m), lowest "
              f"particle {body_y.min():+.4f} m, speed {row['speed']:.4f} m/s (vertical "
              f"{row['vertical_speed']:.4f}), "
              f"{'at rest' if row['at_rest'] else 'NOT at rest'}, wall {row['wall_time']:.0f} s",
              flush=True)
    else:
        target = floating_height(dim, density)
        row.update(sinks=False, floating_height=target, final_height=heights[-1],
                   risen=bool(heights[-1] > 0.9 * target))
        print(f"{dim}D dx={dx:g} density {density:g}: centre {heights[-1]:.4f} m at "
              f"t = {sim.t:.2f} s (afloat at {target:.4f} m), "
              f"{'risen' if row['risen'] else 'NOT risen'}, wall {row['wall_time']:.0f} s",
              flush=True)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, nargs="+", choices=(2, 3), default=[2])
    parser.add_argument("--dx", type=float, default=0.025)
    parser.add_argument("--densities", type=float, nargs="+", default=[2000.0, 10000.0, 800.0])
    parser.add_argument("--t-end", type=float, default=2.5)
    parser.add_argument("--backend", choices=("reference", "parallel", "gpu"),
                        default="parallel")
    parser.add_argument("--precision", default=None)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    record = run_record("resting_bodies", with_card=args.backend == "gpu")
    record["rows"] = [run(dim, args.dx, density, args.t_end, args.backend, args.precision)
                      for dim in args.dim for density in args.densities]
    print(f"wrote {write_record(record, args.out, 'resting_bodies')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
