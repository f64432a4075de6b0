"""Checks of the benchmark tools themselves (not benchmarks; CPU, seconds):

    python -m pytest benchmarks/test_tools.py

The fits must recover known exponents and fixed costs, the saturated range must start
where the fixed cost stops mattering, the floor's neighbour counts must agree with the
brute-force pair finder, and its traffic must follow the device state's row sizes.
"""

from __future__ import annotations

import numpy as np
import pytest

from twinsph.geometry import build_particles, default_domain
from twinsph.grid import make_grid, n_cells
from twinsph.particles import FLUID, LOST, WALL
from twinsph.reference.table import brute_force_pairs, build_table

from .floor import count_neighbours, field_bytes, floor_rows, kernel_traffic, scene_counts
from .scaling import fit_exponent, fit_fixed_cost, saturated_rows
from .scenes import dam_break
from .speedup import speedups

SIZES = [1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7]


def test_fit_exponent_recovers_a_power_law():
    t = [2e-9 * n**1.07 for n in SIZES]
    assert fit_exponent(SIZES, t)["exponent"] == pytest.approx(1.07, abs=1e-9)


def test_fixed_cost_fit_recovers_launch_time_and_exponent():
    t = [2.5e-4 + 1.3e-9 * n**1.02 for n in SIZES]
    model = fit_fixed_cost(SIZES, t)
    assert model["t0_s"] == pytest.approx(2.5e-4, rel=1e-3)
    assert model["exponent"] == pytest.approx(1.02, abs=2e-3)


def test_saturated_range_starts_where_the_fixed_cost_is_a_fifth_of_the_step():
    t0 = 2.5e-4
    rows = [{"n_particles": n, "seconds_per_step": t0 + 1.3e-9 * n} for n in SIZES]
    saturated = [r["n_particles"] for r in saturated_rows(rows, t0)]
    # t0 <= 0.2 t  <=>  1.3e-9 N >= 4 t0  <=>  N >= 7.7e5
    assert saturated == [1e6, 3e6, 1e7]


def test_speedup_is_reference_time_over_gpu_time_at_the_same_n():
    rows = [{"backend": "reference", "precision": "float64", "n_particles": 100,
             "seconds_per_step": 2.0},
            {"backend": "gpu", "precision": "float32", "n_particles": 100,
             "seconds_per_step": 0.004},
            {"backend": "gpu", "precision": "float32", "n_particles": 200,
             "seconds_per_step": 0.004}]
    assert speedups(rows) == {"float32": [{"n_particles": 100, "speedup": 500.0}]}


@pytest.mark.parametrize("dim", [2, pytest.param(3, marks=pytest.mark.slow)])  # 3D: ~16 s
def test_floor_neighbour_counts_match_the_brute_force_pairs(dim):
    scene = dam_break(2e3 if dim == 2 else 1e3, dim)  # 3D: 6009 particles, 36e6 pairs
    params = scene.resolve()
    pt, _ = build_particles(scene, params)
    lo, hi = default_domain(pt, params)
    grid = make_grid(lo, hi, params.support, params.periodic)
    head = np.full(n_cells(grid), -1, np.int64)
    next_in_cell, cell_of = np.full(pt.n, -1, np.int64), np.full(pt.n, -1, np.int64)
    build_table(pt.x, pt.kind, grid, head, next_in_cell, cell_of)
    counts = [np.zeros(pt.n, np.int64) for _ in range(4)]
    touched = np.zeros(n_cells(grid), np.int8)
    count_neighbours(pt.x, pt.kind, grid, head, next_in_cell, cell_of, *counts, touched)
    pairs = brute_force_pairs(pt.x, pt.kind != LOST, grid.periodic, grid.box_length,
                              grid.support)
    from_fluid = pairs[pt.kind[pairs[:, 0]] == FLUID]
    assert counts[2].sum() == np.sum(pt.kind[from_fluid[:, 1]] == FLUID)
    assert counts[3].sum() == np.sum(pt.kind[from_fluid[:, 1]] == WALL)
    # every neighbour is a candidate, and the candidates hold each particle itself
    fluid = pt.kind == FLUID
    assert np.all(counts[0][fluid] >= counts[2][fluid] + counts[3][fluid] + 1)


def test_floor_traffic_follows_the_device_row_sizes():
    c = scene_counts(2e3, 2)
    f32 = {r["stage"]: r for r in floor_rows(c, "float32")}
    f64 = {r["stage"]: r for r in floor_rows(c, "float64")}
    rb = field_bytes(2, np.float32)
    # a kick reads kind of all, v and acc of the fluid, writes v of the fluid
    read, written = kernel_traffic("advect_kick", c, rb)
    assert read == c["n"] * 1 + c["n_fluid"] * (8 + 8)
    assert written == c["n_fluid"] * 8
    # float64 moves more in every stage, and the pair stages count the same FLOP
    for stage in f32:
        assert f64[stage]["read_bytes"] > f32[stage]["read_bytes"]
        assert f64[stage]["flop"] == f32[stage]["flop"]
    assert f32["compute_force"]["flop"] > 0


@pytest.mark.parametrize("dim", [2, 3])
def test_dualsphysics_scenes_match_its_kernel_speed_of_sound_and_time_step(dim):
    """The comparison scenes of benchmarks.dualsphysics: DualSPHysics's kernel, h/dp and c0,
    a fluid count near its own, and dt = CFL h / c0 within 3% of the dt its figures imply
    (its step time over its wall time per simulated second)."""
    from .dualsphysics import DUALSPHYSICS, scene_for

    ref = DUALSPHYSICS[dim]
    scene = scene_for(dim, "verlet-dualsphysics")
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    assert (params.kernel, params.h_over_dx, params.c0) == (
        ref["kernel"], ref["h_over_dx"], ref["c0"])
    assert params.integrator == "verlet-dualsphysics"
    fluid = int((particles.kind == FLUID).sum())
    assert 0.9 <= fluid / ref["fluid"] <= 1.1
    their_dt = ref["ms_per_step"] * 1e-3 / ref["wall_s_per_simulated_s"]
    assert params.cfl * params.h / params.c0 == pytest.approx(their_dt, rel=0.03)


def test_big_scene_takes_its_steps_and_records_them(tmp_path):
    """benchmarks.big_scene on the reference at a small size: the scene it builds has about
    the asked-for fluid count, it takes exactly the asked-for steps, and the record says so."""
    import json

    from .big_scene import main

    out = tmp_path / "big.json"
    assert main(["--backend", "reference", "--dim", "2", "--size", "800", "--steps", "2",
                 "--out", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert 0.8 <= row["n_fluid"] / 800 <= 1.25
    assert row["steps_taken"] == len(row["step_s"]) == 2
    assert row["t"] > 0 and row["seconds_per_step"] > 0


def test_onepass_trace_follows_one_particle_step_by_step(tmp_path):
    """benchmarks.onepass_float32 --trace on the reference: one row per step of the asked-for
    range, the Euler phase on the first step, then the end row with no fault."""
    import json

    from .onepass_float32 import main

    out = tmp_path / "trace.json"
    assert main([str(out), "--trace", "--backend", "reference", "--from-step", "0",
                 "--to-step", "3"]) == 0
    rows = json.loads(out.read_text())
    assert [r["step"] for r in rows[:-1]] == [1, 2, 3]
    assert [r["phase"] for r in rows[:-1]] == ["euler", "verlet", "verlet"]
    assert rows[-1] == {"precision": "float64", "end": 3, "fault": None}
    assert all(r["fluid_neighbours"] > 0 and r["rho"] > 900 for r in rows[:-1])


def test_phi_over_q_integral_is_the_integral_of_phi_over_q():
    """int_q^2 Phi(s)/s ds against a fine trapezoid sum, and its derivative -Phi(q)/q."""
    from twinsph.reference.boundary import monaghan_phi

    from .monitor import phi_over_q_integral

    for q in (0.1, 0.5, 2 / 3, 0.8, 1.0, 1.3, 1.9):
        s = np.linspace(q, 2.0, 200_001)
        f = np.array([monaghan_phi(v) / v for v in s])
        quadrature = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(s)))
        assert phi_over_q_integral(q) == pytest.approx(quadrature, rel=1e-6), q
        eps = 1e-6
        slope = (phi_over_q_integral(q + eps) - phi_over_q_integral(q - eps)) / (2 * eps)
        if abs(q - 2 / 3) > 1e-3 and abs(q - 1.0) > 1e-3:
            assert slope == pytest.approx(-monaghan_phi(q) / q, rel=1e-5), q
    assert phi_over_q_integral(2.0) == 0.0


def test_boundary_potential_falls_at_the_rate_the_wall_pushes():
    """A fluid particle above a tank floor moved along the normal: -dU/dy is the force the
    walls put on it along y (m_a sum_k m_k/(m_a + m_k) Gamma chi n_k.y), and U is zero once
    it is 2h from every wall particle."""
    from twinsph import cases
    from twinsph.reference.arrays import SurfaceFrames
    from twinsph.reference.boundary import boundary_strength

    from .monitor import boundary_potential

    scene = cases.get("hydrostatic", dim=2, water_depth=0.2, dx=0.02)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    fluid = np.flatnonzero(particles.kind == FLUID)
    a = fluid[0]
    particles.kind[fluid[1:]] = LOST  # one fluid particle and the tank
    x0 = particles.x[a].copy()
    x0[0] = 0.2  # mid-floor, away from the side walls
    beta = 0.02 * params.c0**2
    for height in (0.5 * params.h, 0.9 * params.h, 1.4 * params.h):
        def potential(y):
            particles.x[a] = [x0[0], y]
            return boundary_potential(particles, params)

        floor_y = particles.x[particles.kind == WALL][:, 1].min()
        y = floor_y + height
        eps = 1e-7
        slope = (potential(y + eps) - potential(y - eps)) / (2 * eps)
        particles.x[a] = [x0[0], y]
        push = 0.0
        frames = SurfaceFrames(particles.normal, particles.tangent1, particles.tangent2,
                               particles.spacing, particles.curved)
        for k in np.flatnonzero(particles.kind == WALL):
            rak = particles.x[a] - particles.x[k]
            push += particles.m[k] / (particles.m[a] + particles.m[k]) * boundary_strength(
                rak, k, frames, params.h, beta) * particles.normal[k, 1]
        assert -slope == pytest.approx(particles.m[a] * push, rel=1e-5), height
    particles.x[a] = [x0[0], floor_y + 2.01 * params.h]
    assert boundary_potential(particles, params) == 0.0


def test_wall_models_runs_each_case_with_both_walls(tmp_path):
    """benchmarks.wall_models at one coarse resolution: a row per case and wall model, each
    with an error, and the dynamic boundary particles' run has more particles (its walls
    are a support deep)."""
    import json

    from .wall_models import main

    out = tmp_path / "walls.json"
    assert main(["--cases", "dam-break-square", "--resolutions", "6", "--boundaries",
                 "repulsive", "dbc", "adami", "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    rows = {r["boundary"]: r for r in record["rows"]}
    assert set(rows) == {"repulsive", "dbc", "adami"} and record["git_commit"]
    for row in rows.values():
        assert row["fault"] is None and 0 <= row["error"] < 1
    assert rows["dbc"]["particles"] > rows["repulsive"]["particles"]
    assert rows["adami"]["particles"] == rows["dbc"]["particles"]  # the same layers


def test_compile_check_covers_every_stage_and_reads_the_registers(tmp_path):
    """Every case's builds include each stage, the dam break in both mass layouts; where
    nvcc is installed, one force build compiles and its registers are read."""
    import shutil

    from .compile_check import compile_stage, configurations

    builds = list(configurations())
    stages = {stage for *_, stage, _ in builds}
    assert stages == {"table", "density", "force", "advect", "surface", "body"}
    force_2d = [options for name, dim, settings, precision, stage, options in builds
                if (name, dim, settings, precision, stage)
                == ("dam-break", 2, {}, "float32", "force")]
    assert {("-DUNIFORM_MASS=1" in o, "-DFRAME_BY_ID=1" in o) for o in force_2d} == {
        (True, True), (False, False)}
    if shutil.which("nvcc") is None:
        pytest.skip("nvcc is not installed: the builds were listed, not compiled")
    kernels = compile_stage("force", force_2d[0], "sm_90", tmp_path)
    assert 0 < kernels["compute_force"]["registers"] <= 255


def test_pysph_compare_reads_the_example_s_counts_and_run_time(tmp_path):
    """run_pysph parses what PySPH's example prints; a stand-in interpreter prints it here
    (PySPH itself is not a dependency)."""
    from .pysph_compare import run_pysph

    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\n"
                    "echo 'No of particles:'\necho '  fluid: 2278'\necho '  boundary: 1660'\n"
                    "echo '  Total: 3938'\necho 'Setup took: 0.07 secs'\n"
                    "echo 'Run took: 5.06 secs'\n")
    fake.chmod(0o755)
    run = run_pysph(str(fake), 1500, tmp_path)
    assert run == {"fluid": 2278, "particles": 3938, "run_s": 5.06, "steps": 1500}


def test_floating_box_records_the_height_against_archimedes(tmp_path):
    """benchmarks.floating_box at a coarse spacing for a short time: one row with the
    samples, Archimedes' height from the box's density, an upright box."""
    import json

    from .floating_box import archimedes_height, main

    out = tmp_path / "box.json"
    assert main(["--dx", "0.05", "--t-end", "0.1", "--out", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert row["target"] == archimedes_height(2) == 0.4 + 0.2 * 0.05 - 0.05 + 0.05
    assert len(row["heights"]) == 2 and row["largest_roll_deg"] < 1.0
    assert abs(row["error_dx"]) < 3.0


@pytest.mark.slow  # ~25 s, out of the README's 5 minutes

def test_fault_matrix_runs_its_rows_cheapest_first_and_keeps_each_outcome(tmp_path):
    """benchmarks.fault_matrix on the reference, two 2D cases for a few milliseconds: a row
    each, cheapest first, run to the end; a row past its allowance is 'unfinished'; the
    GPU's matrix has every case at three spacings in two precisions in 2D."""
    import json

    from .fault_matrix import main, matrix

    out = tmp_path / "faults.json"
    assert main(["--backend", "reference", "--dims", "2", "--only", "hydrostatic",
                 "taylor-green", "--t-end", "0.001", "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    rows = record["rows"]
    assert [r["outcome"] for r in rows] == ["ran", "ran"]
    assert rows[0]["particle_steps"] <= rows[1]["particle_steps"]
    assert all(r["t_reached"] >= 0.001 and r["steps"] > 0 for r in rows)
    assert record["outcomes"] == {"ran": 2} and record["boundary"] == "adami"
    assert main(["--backend", "reference", "--dims", "2", "--only", "hydrostatic",
                 "--t-end", "5", "--row-s", "0", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["rows"][0]["outcome"] == "unfinished"
    gpu_2d = [r for r in matrix("gpu", (2,))]
    assert len(gpu_2d) == 6 * 3 * 2 and {r.refine for r in gpu_2d} == {1.0, 2.0, 4.0}


@pytest.mark.slow  # ~40 s: keeps the README's test command within 5 minutes
def test_scaling_model_halo_counts_equal_a_brute_force_count_from_positions():
    """The halo the model counts (halo.rows_to, as the ranks call it) is every other rank's
    particle within the stencil's reach (reach x cell) of a slab's faces, and holds every
    neighbour (r < 2h, brute force) that a rank's own particles have across a cut."""
    from .scaling_model import first_slabs, halo_matrix, listed_in_grid, scene_positions

    x, kind, grid, params = scene_positions(2e3)
    listed = listed_in_grid(x, kind, grid)
    pairs = brute_force_pairs(x, kind != LOST, grid.periodic, grid.box_length, params.support)
    for ranks in (2, 4):
        slabs, column = first_slabs(x, kind, grid, ranks)
        owner = slabs.owner_of(column)
        counted = halo_matrix(slabs, column, listed, grid.reach).sum(axis=1)
        axis, cell, lo = slabs.axis, grid.cell_size[slabs.axis], grid.lo[slabs.axis]
        for r in range(ranks):
            near_lo = lo + (slabs.bounds[r] - grid.reach) * cell
            near_hi = lo + (slabs.bounds[r + 1] + grid.reach) * cell
            within = (x[:, axis] >= near_lo) & (x[:, axis] < near_hi) & listed & (owner != r)
            assert counted[r] == np.count_nonzero(within)
            crossing = pairs[(owner[pairs[:, 0]] == r) & (owner[pairs[:, 1]] != r)]
            assert within[crossing[:, 1]].all()
            assert counted[r] > 0


def test_scaling_model_strong_efficiency_falls_with_the_card_count():
    """At a fixed particle count more cards give each card less work beside the same halo
    and latencies: the predicted efficiency falls from 2 to 4 to 8 cards."""
    from .scaling_model import fit_halo, measure, predict, single_card

    fit = fit_halo([measure(size) for size in (2e3, 8e3)])
    for link in ("nvlink", "pcie-host-staged"):
        rows = predict(fit, single_card(), "verlet", link, balance="even")["strong"]["1e+08"]
        eff = [rows["rows"][str(r)]["efficiency"]["no_overlap"] for r in (2, 4, 8)]
        assert 1.0 > eff[0] > eff[1] > eff[2] > 0.5
