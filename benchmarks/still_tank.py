"""How still the hydrostatic tank is: the largest fluid speed at 2 s over sqrt(g H).

    python -m benchmarks.still_tank [--resolutions 25 64] [--t-end 2]
        [--schemes default fourtakas no-diffusion] [--backend parallel|reference|gpu]
        [--precision P] [--out FILE]

The `hydrostatic` case (H = 1 m of water at rest, hydrostatic start, the default walls) at
H/dx = each resolution, run to t_end under each density-diffusion scheme: the case's default
(Molteni & Colagrossi 2009), Fourtakas et al. (2019)'s form less its hydrostatic part, and
none. Reported per run: the largest fluid speed over sqrt(g H) (the target is 0.02 at 2 s),
the particles lost, and the pressure error of horizontal layers more than 3h from the side
walls, over rho0 g H against rho0 g (H - y). Writes benchmarks/results/still_tank-<machine>.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import twinsph
from twinsph import cases
from twinsph.particles import FLUID

from .record import run_record, write_record

G = 9.81
DEPTH = 1.0  # [m]
SCHEMES = {"default": {}, "fourtakas": {"delta_method": "fourtakas"},
           "no-diffusion": {"delta": 0.0}}


def run(resolution: int, scheme: str, t_end: float, backend: str, precision) -> dict:
    dx = DEPTH / resolution
    params = {"water_depth": DEPTH, "dx": dx, **SCHEMES[scheme]}
    scene = cases.get("hydrostatic", 2, **params)
    width = cases.case_parameters("hydrostatic", dim=2, **params)["tank_width"]
    sim = twinsph.Simulation(scene, backend=backend, precision=precision)
    start = time.perf_counter()
    sim.run(t_end, progress=False)
    wall = time.perf_counter() - start
    particles, _ = sim.backend.state()
    fluid = np.asarray(particles.kind) == FLUID
    x, v, p = (np.asarray(a)[fluid] for a in (particles.x, particles.v, particles.p))
    h = sim.params.h
    inner = (x[:, 0] > 3 * h) & (x[:, 0] < width - 3 * h)
    errors = []
    for layer in range(resolution):
        sel = inner & (x[:, 1] >= layer * dx) & (x[:, 1] < (layer + 1) * dx)
        if sel.any():
            y = x[sel, 1].mean()
            errors.append(abs(p[sel].mean() - sim.params.rho0 * G * (DEPTH - y))
                          / (sim.params.rho0 * G * DEPTH))
    speed = float(np.linalg.norm(v, axis=1).max() / np.sqrt(G * DEPTH))
    row = {"resolution": resolution, "dx": dx, "scheme": scheme, "overrides": SCHEMES[scheme],
           "backend": backend, "precision": sim.backend.precision, "t_end": sim.t,
           "particles": sim.particle_counts["total"], "lost": int(sim.backend.lost),
           "largest_speed_over_sqrt_gH": speed, "worst_layer_error": max(errors),
           "layer_errors": errors, "wall_time": wall}
    print(f"H/dx={resolution} {scheme:>12}: largest speed {speed:.4f} sqrt(gH), worst layer "
          f"{max(errors):.4f} rho0 g H, lost {row['lost']}, wall {wall:.0f} s", flush=True)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[25])
    parser.add_argument("--t-end", type=float, default=2.0)
    parser.add_argument("--schemes", nargs="+", choices=tuple(SCHEMES), default=list(SCHEMES))
    parser.add_argument("--backend", choices=("reference", "parallel", "gpu"),
                        default="parallel")
    parser.add_argument("--precision", default=None)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    record = run_record("still_tank", with_card=args.backend == "gpu")
    record["rows"] = [run(res, scheme, args.t_end, args.backend, args.precision)
                      for res in args.resolutions for scheme in args.schemes]
    print(f"wrote {write_record(record, args.out, 'still_tank')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
