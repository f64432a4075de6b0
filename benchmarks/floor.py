"""The floor: what one step of the dam break must move and compute, stage by stage.

    python -m benchmarks.floor [--size-2d 1e6] [--size-3d 1e6]
                               [--ceilings CEILINGS.json] [--measured SCALING.json ...]

For one velocity-Verlet step (one force evaluation) of the 2D and the 3D dam break:

- bytes each stage must read and write: every array row a kernel of gpu/*.cu touches, read
  or written once (neighbour rows served from cache), with the row sizes and dtypes of the
  device state (gpu/layout.py `particle_fields`, float32 and float64), summed over the
  stage's launches in a step (`STEP`). The counts are those of the kernels as they stand;
  a changed kernel needs its entry in `kernel_traffic` changed too;
- neighbour candidates checked and neighbours inside the support per fluid particle,
  counted on the CPU with the reference's cell table (the GPU's table has the same cells);
- FLOP per pair, counted by hand from density.cu / force.cu / sph.cuh (`FLOP`, below);
- with --ceilings (benchmarks/ceilings.py) the floor time of each stage, max(bytes /
  bandwidth, FLOP / FMA rate), and with --measured (benchmarks/scaling.py GPU JSONs, the
  row of the same N; speedup.py JSONs too) each stage's achieved fraction floor / measured.

Prints markdown tables (for docs/steps/11-speed.md) and writes
benchmarks/results/floor-<machine>.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from numba import njit

from twinsph.geometry import build_particles, default_domain
from twinsph.grid import make_grid, n_cells
from twinsph.particles import FLUID, WALL
from twinsph.reference.periodic import pair_vector
from twinsph.reference.table import MAX_NEIGHBOUR_CELLS, build_table, neighbour_cells

from .record import run_record, write_record
from .scenes import dam_break, parse_size

# ---------------------------------------------------------------------------- FLOP per pair
# Counted from the CUDA source: +, -, *, / and sqrt one FLOP each (an FMA two); compares,
# fabs and negations none. d = dimension. Wendland kernel, continuity density with delta-SPH,
# artificial viscosity, Monaghan (2005) walls (flat), no laminar viscosity, no shifting.
#   pair_vector (sph.cuh): d (x_a - x_b) + d (d*d) + d (r2 +=)                    = 3d
#   kernel_dwdr: s = 1 - 0.5 q (2), alpha_d (-5 q s s s) / h (6)                   = 8
#   density.cu, fluid b inside the support: sqrt r (1), q = r/h (1), dW/dr (8),
#       f = dW/dr / r (1), v_ab . r_ab (3d), rate += m_b vdotr f (3),
#       delta: diffusion (m_b/rho_b) 2 (rho_a - rho_b) f, += (7)                   = 21 + 3d
#   force.cu, fluid b inside the support: sqrt, r/h, dW/dr, /r (11), v_ab . r_ab (3d),
#       mu = h vdotr / (r2 + eta2) (3), coeff = pa/rho_a^2 + p_b/rho_b^2 (3),
#       artificial viscosity on approach: alpha c0 mu / (0.5 (rho_a + rho_b)), += (6),
#       scale = -m_b coeff f (2), acc += scale r_ab (2d)                           = 25 + 5d
#   force.cu, wall b inside the support: boundary_strength 2D: y = r.n (2d), y/h, Phi (~3),
#       beta/y, *Phi (2), x1 = r.t1 (2d), chi = 1 - |x1|/s (2), gamma chi (1) = 4d + 9;
#       3D (flat): y (2d), gamma (6), x1, x2 (4d), chi1, chi2 (4), chi1 chi2 (1), gamma chi
#       (1) = 6d + 12; then m_b/(m_a + m_b) strength (3), acc += scale n (2d)
FLOP = {
    "candidate": lambda d: 3 * d,  # pair_vector, paid by every candidate the loop measures
    "density_pair": lambda d: 21 + 3 * d,
    "force_fluid_pair": lambda d: 25 + 5 * d,  # on approach; 6 fewer when receding
    "force_wall_pair": lambda d: (4 * d + 9 if d == 2 else 6 * d + 12) + 3 + 2 * d,
}

# ---------------------------------------------------------------------------- one step
#: The kernel launches of one velocity-Verlet step with continuity density (driver.step:
#: kick, density at dt/2, drift, build_table, density at dt/2, force, kick, time step).
STEP = {
    "build_table": ["calc_hash", "sort", "reorder_data", "memset_cell_start",
                    "find_cell_range", "watch"],
    "compute_density_pressure": ["compute_density_rate", "update_density_pressure"] * 2,
    "compute_force": ["compute_force"],
    "advect": ["advect_kick", "advect_drift", "advect_kick"],
    "time_step": ["fluid_time_step"],
}
#: Estimated traffic of the sort as called (ndarray.sort of the int64 keys in place: thrust
#: stable sort -> CUB radix sort): a histogram pass over the keys (read 8) and 8 passes of
#: 8 bits over 64-bit keys (read 8, write 8 each) [bytes per particle]. An estimate, not a
#: count of the library's kernels. (cupy.argsort, used before: ~288, with the 64-bit
#: index array carried through every pass and a copy of the keys.)
SORT_AS_CALLED_BYTES = 8 + 8 * 16


@njit(cache=True)
def count_neighbours(x, kind, grid, head, next_in_cell, cell_of, candidates, fluid_candidates,
                     fluid_neighbours, wall_neighbours, touched_cell):
    """Per fluid particle a: particles in the 3^d cells around it (candidates, self
    included), fluid ones among them, fluid and wall particles within the support (b != a);
    marks the cells the pair kernels read (touched_cell, n_cells)."""
    cells = np.empty(MAX_NEIGHBOUR_CELLS, np.int64)
    rab = np.empty(x.shape[1])
    support2 = grid.support * grid.support
    for a in range(x.shape[0]):
        if kind[a] != 0 or cell_of[a] < 0:  # FLUID
            continue
        n_near = neighbour_cells(cell_of[a], grid, cells)
        for c in range(n_near):
            touched_cell[cells[c]] = 1
            b = head[cells[c]]
            while b >= 0:
                candidates[a] += 1
                if kind[b] == 0:
                    fluid_candidates[a] += 1
                if b != a:
                    r2 = pair_vector(x, a, b, grid.periodic, grid.box_length, rab)
                    if r2 < support2:
                        if kind[b] == 0:
                            fluid_neighbours[a] += 1
                        elif kind[b] == 1:  # WALL
                            wall_neighbours[a] += 1
                b = next_in_cell[b]


def scene_counts(target: float, dim: int) -> dict:
    """Particle, cell and neighbour counts of the dam break's first step (no Simulation:
    only the particles and the cell table are built)."""
    scene = dam_break(target, dim)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    lo, hi = default_domain(particles, params)
    grid = make_grid(lo, hi, params.support, params.periodic)
    n = particles.n
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell = np.full(n, -1, np.int64)
    cell_of = np.full(n, -1, np.int64)
    build_table(particles.x, particles.kind, grid, head, next_in_cell, cell_of)
    counts = [np.zeros(n, np.int64) for _ in range(4)]
    touched = np.zeros(n_cells(grid), np.int8)
    count_neighbours(particles.x, particles.kind, grid, head, next_in_cell, cell_of, *counts,
                     touched)
    fluid = particles.kind == FLUID
    in_touched = (cell_of >= 0) & (touched[np.maximum(cell_of, 0)] == 1)

    def mean(values):
        return float(values[fluid].mean())

    return {
        "target_fluid": target, "dim": dim, "dx": scene.dx, "h_over_dx": params.h_over_dx,
        "kernel": params.kernel, "n": int(n), "n_fluid": int(fluid.sum()),
        "n_wall": int((particles.kind == WALL).sum()),
        "n_touched": int(in_touched.sum()),
        "n_wall_touched": int((in_touched & (particles.kind == WALL)).sum()),
        "cells": int(n_cells(grid)), "cells_occupied": int((head >= 0).sum()),
        "cells_touched": int(touched.sum()),
        "candidates_per_fluid": mean(counts[0]),
        "fluid_candidates_per_fluid": mean(counts[1]),
        "fluid_neighbours_per_fluid": mean(counts[2]),
        "wall_neighbours_per_fluid": mean(counts[3]),
    }


def dam_break_fields(dim: int, real) -> list:
    """The device arrays of the dam break (gpu/layout.py `particle_fields`; one mass per
    kind and the walls one run of scene indices, so no mass or frame_id array)."""
    from twinsph.gpu.layout import particle_fields

    return particle_fields(dim, real, has_frames=True, has_bodies=False,
                           integrator="verlet", shifting=False, uniform_mass=True,
                           frames_by_id=True)


def field_bytes(dim: int, real) -> dict[str, int]:
    """Bytes per row of each device array of the dam break (gpu/layout.py)."""
    return {f.name: f.row_bytes() for f in dam_break_fields(dim, real)}


def gathered_names(dim: int) -> list[str]:
    """The arrays build_table gathers (the others are rewritten after each sort, or are
    the walls' frame table)."""
    from twinsph.gpu.layout import GATHERED

    return [f.name for f in dam_break_fields(dim, np.float32) if f.storage == GATHERED]


def kernel_traffic(kernel: str, c: dict, rb: dict[str, int]) -> tuple[int, int]:
    """(bytes read, bytes written) of one launch of `kernel` (see the module docstring)."""
    n, nf, nt, nwt = c["n"], c["n_fluid"], c["n_touched"], c["n_wall_touched"]
    cells, occupied, touched = c["cells"], c["cells_occupied"], c["cells_touched"]
    gathered = sum(rb[name] for name in gathered_names(c["dim"]))
    if kernel == "calc_hash":  # x, kind, original_id -> sort_key (int64)
        return n * (rb["x"] + rb["kind"] + rb["original_id"]), n * 8
    if kernel == "sort":  # the least any sort must do: read the keys, write them sorted
        return 8 * n, 8 * n
    if kernel == "reorder_data":  # the sorted keys (int64), sorted_index (int32) and every
        # gathered array, once each (the 'scratch' gather of large scenes copies each array
        # back too: + gathered read and written, gpu/layout.py)
        return n * (8 + 4 + gathered), n * gathered
    if kernel == "memset_cell_start":
        return 0, 4 * cells
    if kernel == "find_cell_range":  # x, kind, original_id -> sorted_index (int32), start
        # and end per occupied cell (the rows either side from cache; each kernel recomputes
        # a particle's cell from x, gpu/layout.py)
        read = n * (rb["x"] + rb["kind"] + rb["original_id"])
        return read, n * 4 + 8 * occupied
    if kernel == "watch":  # original_id only for a faulty particle
        return n * (rb["x"] + rb["v"] + rb["kind"]) + nf * rb["rho"], 0
    if kernel == "compute_density_rate":  # fluid a and fluid b: x, v, rho; kind and x of all
        # (the cell); drho and the count of every row (zero where there is no sum)
        fluid_rows = rb["v"] + rb["rho"]
        return n * (rb["kind"] + rb["x"]) + nf * fluid_rows + 8 * touched, n * (
            rb["drho"] + rb["n_fluid_neighbours"])
    if kernel == "update_density_pressure":
        return n * rb["kind"] + nf * (rb["x"] + rb["rho"] + rb["drho"]), nf * (
            rb["rho"] + rb["p"])
    if kernel == "compute_force":  # x of every candidate; fluid rows; wall frames near fluid
        fluid_rows = rb["v"] + rb["rho"] + rb["p"]
        # a wall's frame row, at its original_id less the first wall's (gpu/layout.py FRAME)
        wall_rows = rb["original_id"] + rb["normal"] + rb["tangent1"] + rb["spacing"]
        if c["dim"] == 3:  # boundary_strength reads whether the wall is curved, and t2
            wall_rows += rb["curved"] + rb["tangent2"]
        read = n * rb["kind"] + nt * rb["x"] + nf * fluid_rows
        return read + nwt * wall_rows + 8 * touched, n * (rb["acc"] + rb["visc_max"])
    if kernel == "advect_kick":
        return n * rb["kind"] + nf * (rb["v"] + rb["acc"]), nf * rb["v"]
    if kernel == "advect_drift":
        return n * rb["kind"] + nf * (rb["x"] + rb["v"]), nf * rb["x"]
    if kernel == "fluid_time_step":
        return n * rb["kind"] + nf * (rb["acc"] + rb["visc_max"]), 0
    raise ValueError(f"kernel={kernel!r} is not valid: expected one of those in STEP")


def stage_flops(stage: str, c: dict) -> float:
    """FLOP of one step's launches of `stage` (the pair stages; the rest are negligible)."""
    d, nf = c["dim"], c["n_fluid"]
    if stage == "compute_density_pressure":  # two passes; pair_vector on fluid candidates
        per = (c["fluid_candidates_per_fluid"] - 1) * FLOP["candidate"](d) + (
            c["fluid_neighbours_per_fluid"] * FLOP["density_pair"](d))
        return 2 * nf * per
    if stage == "compute_force":  # pair_vector on every candidate
        per = (c["candidates_per_fluid"] - 1) * FLOP["candidate"](d) + (
            c["fluid_neighbours_per_fluid"] * FLOP["force_fluid_pair"](d)
            + c["wall_neighbours_per_fluid"] * FLOP["force_wall_pair"](d))
        return nf * per
    return 0.0


def floor_rows(c: dict, precision: str) -> list[dict]:
    real = np.float64 if precision == "float64" else np.float32
    rb = field_bytes(c["dim"], real)
    rows = []
    for stage, kernels in STEP.items():
        read = written = 0
        for kernel in kernels:
            r, w = kernel_traffic(kernel, c, rb)
            read, written = read + r, written + w
        rows.append({"stage": stage, "launches": len(kernels), "read_bytes": read,
                     "written_bytes": written, "flop": stage_flops(stage, c)})
    return rows


def measured_stage_times(records: list[dict], dim: int, precision: str, n: int) -> dict | None:
    """Stage seconds per step of the GPU row (scaling or speed-up JSON) with this N, dim and
    precision."""
    for record in records:
        if record.get("dim") != dim:
            continue
        for row in record["rows"]:
            if row.get("backend", record.get("backend")) != "gpu":
                continue
            if row["n_particles"] == n and row["precision"] == precision:
                return {"stages": row["stage_seconds_per_step"],
                        "step": row["seconds_per_step"], "card": record.get("card")}
    return None


def add_fractions(rows: list[dict], ceilings: dict | None, measured: dict | None,
                  precision: str) -> None:
    if ceilings is None:
        return
    bandwidth = ceilings["copy"]["bytes_per_s"]
    rate = ceilings["fma"][precision]["flop_per_s"]
    for row in rows:
        row["floor_s"] = max((row["read_bytes"] + row["written_bytes"]) / bandwidth,
                             row["flop"] / rate)
        row["bound_by"] = ("memory" if (row["read_bytes"] + row["written_bytes"]) / bandwidth
                           >= row["flop"] / rate else "FMA")
        if measured is not None and row["stage"] in measured["stages"]:
            row["measured_s"] = measured["stages"][row["stage"]]
            if row["measured_s"] > 0:
                row["achieved_fraction"] = row["floor_s"] / row["measured_s"]


def markdown(result: dict) -> str:
    out = []
    c2 = {c["dim"]: c for c in result["scenes"]}
    out.append("| dam break | N (fluid) | cells (occupied / read) | candidates per fluid "
               "particle (fluid) | fluid neighbours in 2h | wall neighbours in 2h |")
    out.append("|---|---|---|---|---|---|")
    for d, c in sorted(c2.items()):
        out.append(f"| {d}D, h/dx {c['h_over_dx']}, {c['kernel']} | {c['n']:,} "
                   f"({c['n_fluid']:,}) | {c['cells_occupied']:,} / {c['cells_touched']:,} | "
                   f"{c['candidates_per_fluid']:.1f} ({c['fluid_candidates_per_fluid']:.1f}) | "
                   f"{c['fluid_neighbours_per_fluid']:.1f} | "
                   f"{c['wall_neighbours_per_fluid']:.2f} |")
    out.append("")
    out.append("FLOP per pair (counted from the source, benchmarks/floor.py `FLOP`): "
               + "; ".join(f"{d}D: candidate {FLOP['candidate'](d)}, density pair "
                           f"{FLOP['density_pair'](d)}, force fluid pair "
                           f"{FLOP['force_fluid_pair'](d)}, force wall pair "
                           f"{FLOP['force_wall_pair'](d)}" for d in sorted(c2)) + ".")
    out.append("")
    has_fraction = any("floor_s" in r for t in result["tables"] for r in t["rows"])
    head = ("| case | stage | launches | read B/particle | written B/particle | "
            "FLOP/particle |")
    rule = "|---|---|---|---|---|---|"
    if has_fraction:
        head += " floor us (bound) | measured us | achieved |"
        rule += "---|---|---|"
    out += [head, rule]
    for table in result["tables"]:
        n = table["n"]
        total_bytes = total_flop = 0.0
        for r in table["rows"]:
            total_bytes += r["read_bytes"] + r["written_bytes"]
            total_flop += r["flop"]
            line = (f"| {table['dim']}D {table['precision']} | {r['stage']} | {r['launches']} | "
                    f"{r['read_bytes'] / n:.1f} | {r['written_bytes'] / n:.1f} | "
                    f"{r['flop'] / n:.0f} |")
            if has_fraction:
                floor = f"{r['floor_s'] * 1e6:.1f} ({r['bound_by']})" if "floor_s" in r else "-"
                meas = f"{r['measured_s'] * 1e6:.1f}" if "measured_s" in r else "-"
                frac = (f"{r['achieved_fraction']:.0%}" if "achieved_fraction" in r else "-")
                line += f" {floor} | {meas} | {frac} |"
            out.append(line)
        line = (f"| {table['dim']}D {table['precision']} | **step** | "
                f"{sum(r['launches'] for r in table['rows'])} | "
                f"{total_bytes / n:.1f} (read + written) | | {total_flop / n:.0f} |")
        if has_fraction:
            floor = sum(r.get("floor_s", 0.0) for r in table["rows"])
            step = table.get("measured_step_s")
            line += (f" {floor * 1e6:.1f} | {step * 1e6:.1f} | {floor / step:.0%} |"
                     if step else f" {floor * 1e6:.1f} | - | - |")
        out.append(line)
    out.append("")
    out.append(f"The sort's row counts the least a sort must move (read the keys, write them "
               f"sorted: 16 B per particle); the in-place key sort as called moves an "
               f"estimated {SORT_AS_CALLED_BYTES} B per particle (8 radix passes over 64-bit "
               f"keys).")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size-2d", type=parse_size, default=1e6, help="fluid target, 2D")
    parser.add_argument("--size-3d", type=parse_size, default=1e6, help="fluid target, 3D")
    parser.add_argument("--ceilings", default=None, help="benchmarks/ceilings.py JSON")
    parser.add_argument("--measured", nargs="*", default=[],
                        help="benchmarks/scaling.py or speedup.py GPU JSONs (rows of the "
                             "same N)")
    parser.add_argument("--out", default=None, help="JSON file or folder")
    parser.add_argument("--markdown", default=None, help="also write the tables here")
    parser.add_argument("--commit", default=None)
    args = parser.parse_args(argv)
    for path in [args.ceilings, *args.measured]:
        if path and not Path(path).is_file():
            parser.error(f"{path!r} is not a file: expected a JSON of benchmarks/ceilings.py "
                         "(--ceilings) or benchmarks/scaling.py / speedup.py (--measured)")
    ceilings = json.loads(Path(args.ceilings).read_text()) if args.ceilings else None
    measured = [json.loads(Path(p).read_text()) for p in args.measured]
    record = run_record("floor", args.commit, with_card=False)
    record["card"] = ceilings["card"] if ceilings else None
    record["scenes"], record["tables"] = [], []
    for dim, target in ((2, args.size_2d), (3, args.size_3d)):
        c = scene_counts(target, dim)
        record["scenes"].append(c)
        for precision in ("float32", "float64"):
            rows = floor_rows(c, precision)
            times = measured_stage_times(measured, dim, precision, c["n"])
            add_fractions(rows, ceilings, times, precision)
            table = {"dim": dim, "precision": precision, "n": c["n"], "rows": rows}
            if times is not None:
                table["measured_step_s"] = times["step"]
                table["measured_card"] = times["card"]
            record["tables"].append(table)
    record["flop_per_pair"] = {f"{d}D": {k: f(d) for k, f in FLOP.items()} for d in (2, 3)}
    record["sort_as_called_bytes_per_particle"] = SORT_AS_CALLED_BYTES
    text = markdown(record)
    record["markdown"] = text
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    print(f"wrote {write_record(record, args.out, 'floor')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
