"""A scaling model for one slab a card: halos measured, link and compute assumed.

    python -m benchmarks.scaling_model [--sizes 1e5 1e6 4e6] [--out DIR_OR_FILE]

No card runs here. Three parts, each input's source kept in the record:

1. Measured decompositions. The 3D dam break (benchmarks.scenes.dam_break) is built at each
   `--sizes` fluid target from its shapes (no step is taken) and cut for R = 2, 4, 8 by the
   functions the ranks code calls (twinsph/ranks/decomposition.py and halo.py): the first
   slabs across the domain's longest axis, then the first rebuild's turn to the working
   particles' longest extent, then each rank's halo by `halo.rows_to`. Only the start of
   the run is measured; a developed flow is not (it needs a run of the 3D scene).
2. A fit: halo particles per rank = c_R N^(2/3) at fixed geometry (a slab's halo is its two
   faces' area times the stencil's reach, in particles: (a/dx)^2 (2h/dx), with N ~ (a/dx)^3),
   extrapolated to 1e8 and 1e9 fluid particles.
3. The model of a step on R cards, per rank:
       T = t_pp (N_max + f_halo H) + E + C                     (no overlap)
       T = max(t_pp N_max, E) + t_pp f_halo H + C              (exchange under interior work)
   N_max the largest owned count, H the largest halo, t_pp the single-card cost per
   particle-step (measured), f_halo the share of it a halo row costs (it is sorted and
   listed, never computed: the build_table share, measured), E the exchanges of a step
   (bytes / link bandwidth + a latency per exchange, assumed), C the small collectives
   (a latency each, assumed). Strong-scaling efficiency T(R0) R0 / (T(R) R), weak
   T(1) / T(R) at a fixed count per card.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from twinsph.geometry import build_particles, default_domain
from twinsph.gpu.layout import FRAME, GATHERED, particle_fields
from twinsph.grid import make_grid
from twinsph.particles import BODY, FLUID, LOST, WALL
from twinsph.ranks import halo
from twinsph.ranks.decomposition import (
    Slabs,
    balanced_slabs,
    columns_of,
    cut_axis,
    turned_axis,
    working_counts,
    working_extent,
)

from .record import RESULTS, run_record, write_record
from .scenes import dam_break

RANKS = (2, 4, 8)
RESULTS_H100 = "H100-80GB-HBM3"

# ------------------------------------------------------------------ assumed link and latency
#: Bytes per second per card and direction [B/s]. NVLink: the NCCL all-reduce bus bandwidth
#: measured on the x2/x4/x8 kinds for 1 GiB (KINDS.md: 329, 355, 361 GB/s), taken as what a
#: point-to-point send reaches (none measured; NVLink 4 on H100 SXM is 450 GB/s a direction
#: by the datasheet). PCIe: Gen5 x16 is 64 GB/s a direction by the standard, ~50 achieved,
#: and host staging crosses it twice (device to host, host to device): 25 GB/s.
LINKS = {
    "nvlink": {2: 329e9, 4: 355e9, 8: 361e9, "source": "measured all-reduce busbw (KINDS.md)"},
    "pcie-host-staged": {2: 25e9, 4: 25e9, 8: 25e9,
                         "source": "assumed: PCIe Gen5 x16 ~50 GB/s achieved, crossed twice"},
}
#: Latency of one exchange with the neighbour slabs (a grouped send/receive) [s], and of
#: one small collective (an all-reduce of a few numbers) [s]: assumed, typical NCCL/MPI
#: figures inside one host.
EXCHANGE_LATENCY_S = 15e-6
COLLECTIVE_LATENCY_S = 15e-6
#: Device memory a particle holds on one card [bytes]: CuPy's reserved pool over the
#: particles, measured at 1e8 (big_scene), and the card's usable share assumed.
CARD_BYTES = 85_017_493_504  # H100 80GB HBM3 device_total_bytes (big_scene)
USABLE_SHARE = 0.9


def single_card() -> dict:
    """The measured inputs, read from benchmarks/results/ (3D, float32, H100)."""
    big = json.loads((RESULTS / f"big_scene-3d-1e8-{RESULTS_H100}-2026-12-21.json").read_text())
    row = big["rows"][0]
    dsph = json.loads((RESULTS / f"dualsphysics-{RESULTS_H100}-2026-12-21.json").read_text())
    rows = {r["integrator"]: r for r in dsph["rows"]
            if r["dim"] == 3 and r["cells_per_support"] == 1 and r["precision"] == "float32"}
    out = {}
    for integrator in ("verlet", "verlet-dualsphysics"):
        d = rows[integrator]
        build_share = d["stage_seconds_per_step"]["build_table"] / d["seconds_per_step"]
        out[integrator] = {"source_1e6": f"dualsphysics-{RESULTS_H100}-2026-12-21.json",
                           "ns_per_particle_step_1e6": d["ns_per_particle_step"],
                           "n_particles_1e6": d["n_particles"],
                           "n_fluid_1e6": d["n_fluid"],
                           "build_table_share": build_share}
    out["verlet"] |= {"ns_per_particle_step": row["ns_per_particle_step"],
                      "n_particles": row["n_particles"], "n_fluid": row["n_fluid"],
                      "source": f"big_scene-3d-1e8-{RESULTS_H100}-2026-12-21.json"}
    one = out["verlet-dualsphysics"]
    one |= {"ns_per_particle_step": one["ns_per_particle_step_1e6"],
            "n_particles": one["n_particles_1e6"], "n_fluid": one["n_fluid_1e6"],
            "source": one["source_1e6"] + " (at 1.2e6; assumed flat to 1e8)"}
    out["device_bytes_per_particle"] = row["device_bytes_reserved_per_particle"]
    out["device_bytes_source"] = ("big_scene 1e8: device_bytes_reserved_per_particle "
                                  "(CuPy's pool after the steps over N)")
    return out


# ------------------------------------------------------------------ decompositions
def scene_positions(target_fluid: float):
    """(x (N, 3), kind (N,), grid, params) of the 3D dam break at `target_fluid`, built
    from its shapes as Simulation builds them (no step taken)."""
    scene = dam_break(target_fluid, 3)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    lo, hi = default_domain(particles, params)
    grid = make_grid(lo, hi, params.support, params.periodic, params.cells_per_support,
                     params.skin)
    return particles.x, particles.kind, grid, params


def first_slabs(x: np.ndarray, kind: np.ndarray, grid, ranks: int) -> tuple[Slabs, np.ndarray]:
    """The slabs after the first table build, as RankBackend chooses them (its __init__,
    then _migrate at the first rebuild_table, with every rank's rows here at once): the
    domain's longest axis, turned to the working particles' longest extent. Returns the
    slabs and each particle's column along their axis."""
    axis = cut_axis(grid)
    lo, hi = working_extent(x, kind)
    axis = turned_axis(lo, hi, axis)
    column = columns_of(x, grid, axis)
    counts = working_counts(column, kind, int(grid.shape[axis]))
    return balanced_slabs(counts, ranks, axis, bool(grid.periodic[axis])), column


def listed_in_grid(x: np.ndarray, kind: np.ndarray, grid) -> np.ndarray:
    """(N,) bool: the particle is in the table (inside the grid, not lost): what
    RankBackend's `listed` holds (cell_of >= 0)."""
    cell = np.floor((x - grid.lo) / grid.cell_size)
    inside = ((cell >= 0) & (cell < grid.shape)).all(axis=1)
    return inside & (kind != LOST)


def halo_matrix(slabs: Slabs, column: np.ndarray, listed: np.ndarray, reach: int) -> np.ndarray:
    """(R, R) int64: [r, s] the rows of rank s's own particles that rank r holds as halo,
    from `halo.rows_to` called as rank s calls it on its own rows."""
    owner = slabs.owner_of(column)
    matrix = np.zeros((slabs.ranks, slabs.ranks), np.int64)
    for s in range(slabs.ranks):
        mine = np.flatnonzero(owner == s)
        for r, rows in enumerate(halo.rows_to(slabs, column[mine], listed[mine], reach, s)):
            matrix[r, s] = len(rows)
    return matrix


def measure(target_fluid: float, ranks=RANKS) -> dict:
    """Owned and halo counts per rank for each R, at the start of the 3D dam break."""
    x, kind, grid, params = scene_positions(target_fluid)
    listed = listed_in_grid(x, kind, grid)
    row = {"target_fluid": target_fluid, "n_particles": int(len(x)),
           "n_fluid": int(np.count_nonzero(kind == FLUID)),
           "n_wall": int(np.count_nonzero(kind == WALL)), "dx": params.dx,
           "support": params.support, "cell_size": grid.cell_size.tolist(),
           "grid_shape": grid.shape.tolist(), "reach": grid.reach, "ranks": {}}
    for r in ranks:
        slabs, column = first_slabs(x, kind, grid, r)
        matrix = halo_matrix(slabs, column, listed, grid.reach)
        owned = np.bincount(slabs.owner_of(column), minlength=r)
        working = (kind == FLUID) | (kind == BODY)
        owned_working = np.bincount(slabs.owner_of(column)[working], minlength=r)
        halos = matrix.sum(axis=1)
        halo_walls = halo_matrix(slabs, column, listed & (kind == WALL), grid.reach).sum(axis=1)
        row["ranks"][str(r)] = {
            "axis": slabs.axis, "column_bounds": slabs.bounds.tolist(),
            "owned": owned.tolist(), "owned_working": owned_working.tolist(),
            "halo": halos.tolist(), "halo_walls": halo_walls.tolist(),
            "halo_max": int(halos.max()), "halo_mean": float(halos.mean()),
            "owned_max": int(owned.max()), "neighbours_max": int((matrix > 0).sum(axis=1).max()),
        }
    return row


# ------------------------------------------------------------------ bytes
def refresh_bytes(real_bytes: int, dim: int = 3) -> int:
    """Bytes a halo row carries in a refresh: halo.REFRESHED (x, v: d reals; rho, p,
    rho_start: one each)."""
    columns = {"x": dim, "v": dim}
    return sum(columns.get(name, 1) for name in halo.REFRESHED) * real_bytes


def build_bytes(real, integrator: str, dim: int = 3) -> tuple[int, int]:
    """Bytes a halo row carries when the halo is chosen again (a rebuild): the GPU's
    gathered row (gpu/layout.py particle_fields: what follows a particle through the sort),
    and a wall's frame row on top (normal, tangents, spacing, curved)."""
    fields = particle_fields(dim, real, has_frames=True, has_bodies=False,
                             integrator=integrator, shifting=False, uniform_mass=True,
                             frames_by_id=True)
    gathered = sum(f.row_bytes() for f in fields if f.storage == GATHERED)
    frame = sum(f.row_bytes() for f in fields if f.storage == FRAME)
    return gathered, frame


#: Refreshes of the halo per step with the table kept (RankBackend.refresh_halo calls
#: that send, no adami, no bodies): velocity Verlet's kick changes v, its half-step density
#: pass refreshes (1) and changes rho; the drift changes x, the evaluation's density pass
#: refreshes (2) and changes rho, its force pass refreshes (3). The one-pass integrator:
#: the advect, then the pressure (local), then one refresh before the force pass (1).
#: Where the table is rebuilt the evaluation's density pass needs none (the build sent the
#: rows), so a rebuilt step sends one refresh fewer under Verlet; the one-pass one the same.
REFRESHES_PER_STEP = {"verlet": {"kept": 3, "rebuilt": 2},
                      "verlet-dualsphysics": {"kept": 1, "rebuilt": 1}}
#: Small collectives per step (RankBackend): the time step (one Allreduce), and at a
#: rebuild the extent, the column counts, the lost and migrated counts and two
#: exchange_counts (6); with a skin the largest displacement (1) at every kept step.
COLLECTIVES = {"step": 1, "rebuild": 6, "kept_with_skin": 1}
#: Data exchanges at a rebuild: the migration and the halo's build (2).
REBUILD_EXCHANGES = 2


# ------------------------------------------------------------------ the fit
def fit_halo(rows: list[dict], ranks=RANKS) -> dict:
    """Per rank k of R: fluid_k = f_k N_f (the share at the largest size: the cuts balance
    the fluid), walls_k = w_k N_f^(2/3) and halo_k = c_k N_f^(2/3) (least squares in the
    coefficient at the fixed exponent), with the free exponent of the largest halo and
    the worst relative residual beside them."""
    n = np.array([r["n_fluid"] for r in rows], float)
    basis = n ** (2 / 3)

    def coefficient(values):
        return (basis @ values) / (basis @ basis)

    out = {"form": "fluid_k = f_k n_fluid; walls_k = w_k n_fluid^(2/3); "
                   "halo_k = c_k n_fluid^(2/3)", "ranks": {}}
    for r in ranks:
        per = [row["ranks"][str(r)] for row in rows]
        fluid = np.array([p["owned_working"] for p in per], float)  # (sizes, R)
        walls = np.array([p["owned"] for p in per], float) - fluid
        halos = np.array([p["halo"] for p in per], float)
        c = coefficient(halos)
        largest = halos.max(axis=1)
        free = float(np.polyfit(np.log(n), np.log(largest), 1)[0]) if len(n) > 1 else None
        out["ranks"][str(r)] = {
            "f": (fluid[-1] / n[-1]).tolist(), "w": coefficient(walls).tolist(),
            "c": c.tolist(), "halo_max_free_exponent": free,
            "halo_worst_relative_residual": float(np.max(np.abs(np.outer(basis, c) - halos)
                                                         / np.maximum(halos, 1)))}
    walls = np.array([row["n_particles"] - row["n_fluid"] for row in rows], float)
    out["walls_w"] = float(coefficient(walls))
    return out


def extrapolate(fit: dict, n_fluid: float, r: int, balance: str = "measured") -> dict:
    """(R,) fluid, wall and halo rows of each rank at n_fluid fluid particles on r cards.
    balance 'measured': each rank's fluid share as cut at the largest measured size (whole
    columns: an upper bound of the imbalance at larger sizes, where a slab holds more
    columns); 'even': 1/R each."""
    scale = n_fluid ** (2 / 3)
    if r == 1:
        return {"fluid": np.array([n_fluid]), "walls": np.array([fit["walls_w"] * scale]),
                "halo": np.zeros(1)}
    f = fit["ranks"][str(r)]
    share = np.array(f["f"]) if balance == "measured" else np.full(r, 1.0 / r)
    return {"fluid": share * n_fluid, "walls": np.array(f["w"]) * scale,
            "halo": np.array(f["c"]) * scale}


# ------------------------------------------------------------------ the model
def costs(card: dict, precision: str) -> tuple[float, float]:
    """(l, k) [s]: the cost of a listed row (every row: fluid, wall, halo; the build_table
    share of the measured step) and the pair work of a fluid row, from the measured
    single-card step tau N = l N + k N_fluid."""
    tau = card["ns_per_particle_step"] * 1e-9 * (1 if precision == "float32" else 2)
    listed = card["build_table_share"] * tau
    fluid = (1 - card["build_table_share"]) * tau * card["n_particles"] / card["n_fluid"]
    return listed, fluid


def step_time(parts: dict, integrator: str, inputs: dict, link: str, precision: str,
              rebuild_every: int = 1) -> dict:
    """Seconds of one step on R = len(parts['fluid']) cards, by term, for the slowest rank,
    without and with the exchange under the interior work."""
    r = len(parts["fluid"])
    real = 4 if precision == "float32" else 8
    listed, fluid = costs(inputs[integrator], precision)
    own = listed * (parts["fluid"] + parts["walls"]) + fluid * parts["fluid"]
    halo_cost = listed * parts["halo"]
    slowest = int(np.argmax(own + halo_cost))
    compute, halo_compute = float(own[slowest]), float(halo_cost[slowest])
    halo_max = float(parts["halo"].max())
    row = {"owned_max": float((parts["fluid"] + parts["walls"]).max()), "halo_max": halo_max,
           "compute_s": compute, "halo_compute_s": halo_compute}
    if r == 1:
        return row | {"exchange_s": 0.0, "collective_s": 0.0, "bytes_per_step": 0.0,
                      "no_overlap_s": compute, "overlap_s": compute}
    gathered, _ = build_bytes(np.float32 if real == 4 else np.float64, integrator)
    rebuilt = 1.0 / rebuild_every
    counts = REFRESHES_PER_STEP[integrator]
    refreshes = rebuilt * counts["rebuilt"] + (1 - rebuilt) * counts["kept"]
    per_step = halo_max * (refreshes * refresh_bytes(real) + rebuilt * gathered)
    exchanges = refreshes + rebuilt * REBUILD_EXCHANGES
    exchange = per_step / LINKS[link][r] + exchanges * EXCHANGE_LATENCY_S
    collective = COLLECTIVE_LATENCY_S * (COLLECTIVES["step"] + rebuilt * COLLECTIVES["rebuild"]
                                         + (1 - rebuilt) * COLLECTIVES["kept_with_skin"])
    return row | {"exchange_s": exchange, "collective_s": collective,
                  "bytes_per_step": per_step, "refreshes_per_step": refreshes,
                  "no_overlap_s": compute + halo_compute + exchange + collective,
                  "overlap_s": max(compute, exchange) + halo_compute + collective}


def fits(parts: dict, inputs: dict) -> bool:
    """Whether every rank's rows (own and halo) fit one card at the measured bytes per
    particle."""
    rows = parts["fluid"] + parts["walls"] + parts["halo"]
    return bool(rows.max() * inputs["device_bytes_per_particle"] <= USABLE_SHARE * CARD_BYTES)


def predict(fit: dict, inputs: dict, integrator: str, link: str, precision: str = "float32",
            rebuild_every: int = 1, balance: str = "measured") -> dict:
    """Strong scaling at 1e8 and 1e9 fluid particles (base: the fewest cards it fits on)
    and weak scaling at 5e7 fluid particles a card, R = 1, 2, 4, 8."""
    out = {"strong": {}, "weak": {}}
    for n_fluid in (1e8, 1e9):
        times = {}
        for r in (1, *RANKS):
            parts = extrapolate(fit, n_fluid, r, balance)
            if fits(parts, inputs):
                times[r] = step_time(parts, integrator, inputs, link, precision,
                                     rebuild_every)
        base = min(times)
        rows = {}
        for r, t in times.items():
            rows[str(r)] = t | {"efficiency": {
                mode: base * times[base][f"{mode}_s"] / (r * t[f"{mode}_s"])
                for mode in ("no_overlap", "overlap")}}
        out["strong"][f"{n_fluid:.0e}"] = {"base_cards": base, "rows": rows}
    single = step_time(extrapolate(fit, 5e7, 1), integrator, inputs, link, precision)
    for r in (1, *RANKS):
        t = step_time(extrapolate(fit, 5e7 * r, r, balance), integrator, inputs, link, precision,
                      rebuild_every)
        out["weak"][str(r)] = t | {"n_fluid": 5e7 * r, "efficiency": {
            mode: single[f"{mode}_s"] / t[f"{mode}_s"] for mode in ("no_overlap", "overlap")}}
    return out


def table(predictions: dict) -> str:
    """Markdown: strong 1e8 / 1e9 and weak 5e7 a card, no overlap / overlap."""
    lines = ["| integrator | link | balance | case | R=2 | R=4 | R=8 |",
             "|---|---|---|---|---|---|---|"]
    for (integrator, link, balance), p in predictions.items():
        cases = [(f"strong {k}", v["rows"]) for k, v in p["strong"].items()]
        cases.append(("weak 5e7/card", p["weak"]))
        for name, rows in cases:
            cells = []
            for r in RANKS:
                e = rows.get(str(r), {}).get("efficiency")
                cells.append("-" if e is None else
                             f"{e['no_overlap']:.1%} / {e['overlap']:.1%}")
            lines.append(f"| {integrator} | {link} | {balance} | {name} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=float, default=[1e5, 1e6, 4e6])
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    rows = [measure(size) for size in args.sizes]
    for row in rows:
        for r, d in row["ranks"].items():
            print(f"N={row['n_particles']:>9,} R={r}: axis {d['axis']}, owned max "
                  f"{d['owned_max']:,}, halo max {d['halo_max']:,} mean {d['halo_mean']:,.0f}")
    fit = fit_halo(rows)
    inputs = single_card()
    predictions = {(i, link, b): predict(fit, inputs, i, link, balance=b)
                   for i in ("verlet", "verlet-dualsphysics") for link in LINKS
                   for b in ("measured", "even")}
    print(table(predictions))
    record = run_record("scaling_model", with_card=False)
    record |= {
        "scene": "3D dam break (twinsph.cases 'dam-break', martin-moyce), at its start",
        "developed_state": "not measured (needs a run of the 3D scene); the start's slabs "
                           "cut across the column's height",
        "decompositions": rows, "halo_fit": fit, "single_card": inputs,
        "bytes_per_halo_row": {
            "refresh": {"float32": refresh_bytes(4), "float64": refresh_bytes(8),
                        "fields": list(halo.REFRESHED)},
            "build": {p: dict(zip(("gathered", "wall_frame"), build_bytes(t, "verlet"),
                                  strict=True))
                      for p, t in (("float32", np.float32), ("float64", np.float64))},
            "source": "twinsph/ranks/halo.py REFRESHED; gpu/layout.py particle_fields"},
        "assumed": {
            "links_B_per_s": LINKS, "exchange_latency_s": EXCHANGE_LATENCY_S,
            "collective_latency_s": COLLECTIVE_LATENCY_S,
            "refreshes_per_step": REFRESHES_PER_STEP, "collectives": COLLECTIVES,
            "rebuild_exchanges": REBUILD_EXCHANGES,
            "rebuild_every": "1 (table_skin 0, the scene's default: the halo is chosen "
                             "and migration runs at every step)",
            "halo_row_cost": "build_table share of the single-card step per halo row; a "
                             "halo row is sorted and listed, never computed",
            "float64": "twice the float32 time per particle-step (not measured at 1e8)",
            "card_bytes": CARD_BYTES, "usable_share": USABLE_SHARE},
        "predictions": {"|".join(key): p for key, p in predictions.items()},
        "table": table(predictions),
    }
    print("wrote", write_record(record, args.out, "scaling_model-3d-dam-break"))


if __name__ == "__main__":
    main()
