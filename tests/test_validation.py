"""The validation's error measures, its data scaling and its command, on small inputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks import errors, validation, validation_cases
from benchmarks.runner import run_validation

G = 9.81


def test_front_error_is_mean_relative_error_at_the_data_times():
    t_sim = np.array([0.0, 1.0, 2.0])
    z_sim = np.array([1.0, 2.0, 3.0])  # Z = 1 + T
    t_data = np.array([0.5, 1.5])
    z_data = np.array([1.25, 2.75])  # sim there: 1.5, 2.5
    out = errors.front_error(t_sim, z_sim, t_data, z_data)
    assert out["Z"] == pytest.approx(np.mean([0.25 / 1.25, 0.25 / 2.75]))
    assert out["Z-1"] == pytest.approx(np.mean([0.25 / 0.25, 0.25 / 1.75]))
    assert out["points"] == 2


def test_data_times_outside_the_run_are_left_out_not_extrapolated():
    out = errors.front_error([0.0, 1.0], [1.0, 2.0], [0.5, 3.0], [1.5, 9.0])
    assert out["points"] == 1 and out["Z"] == 0.0


def test_curve_error_divides_by_the_largest_measured_value_and_reports_peaks():
    t = np.linspace(0.0, 2.0, 201)
    sim = np.sin(np.pi * t / 2.0)  # peak 1 at t = 1
    t_data = np.array([0.0, 0.5, 1.2, 1.8])
    y_data = np.sin(np.pi * t_data / 2.0) * 2.0  # twice the simulation
    out = errors.curve_error(t, sim, t_data, y_data)
    expected = np.mean(np.abs(y_data / 2.0)) / np.max(np.abs(y_data))
    assert out["error"] == pytest.approx(expected, rel=1e-6)
    assert out["peak_sim"] == pytest.approx(1.0) and out["peak_time_sim"] == pytest.approx(1.0)
    assert out["peak_time_data"] == 1.2


def test_hydrostatic_error_is_the_worst_probe_over_rho0_g_h():
    assert errors.hydrostatic_error([9.0, 5.5], [10.0, 5.0], 20.0) == pytest.approx(0.05)
    assert math.isnan(errors.hydrostatic_error([np.nan, 5.0], [10.0, 5.0], 20.0))


def test_hydrostatic_mean_over_the_last_second_separates_bias_from_oscillation():
    """Probes that oscillate by +/-10% of rho0 g H about 2% below the exact pressure, in
    whole periods over the last second: the end sample sees the oscillation, the mean of
    the last second only the 2% bias."""
    vcase = validation_cases.hydrostatic()
    probes = vcase.probes()
    t = np.linspace(0.0, 10.0, 2001)
    wave = 0.1 * np.sin(2 * np.pi * 4.0 * t + 0.7)
    series = {name: validation_cases.Series(t, (1.0 - y / vcase.length) - 0.02 + wave)
              for name, (_, y) in probes.items()}
    series["lost"] = validation_cases.Series(t, np.zeros_like(t))
    out = vcase.metrics(series)
    assert out["bottom probes: error at t_end"] == pytest.approx(abs(wave[-1] - 0.02), abs=1e-9)
    # (the window holds both ends of its last period: a bias of ~1/200 of the amplitude)
    assert out["bottom probes: error of the last second's mean"] == pytest.approx(0.02,
                                                                                  abs=1e-3)
    assert out["all probes: worst error over t >= t_end/2"] == pytest.approx(0.12, abs=1e-3)


def test_observed_order_of_a_second_order_error():
    dx = np.array([0.1, 0.05, 0.025])
    out = errors.observed_orders(dx, 3.0 * dx**2)
    assert out["pairwise"] == pytest.approx([2.0, 2.0]) and out["fit"] == pytest.approx(2.0)


def test_pareto_front_keeps_only_runs_nothing_beats():
    cost = [1.0, 2.0, 3.0, 4.0, 5.0]
    err = [0.5, 0.6, 0.2, np.nan, 0.1]
    assert errors.pareto_front(cost, err).tolist() == [0, 2, 4]


def test_every_scored_data_set_loads_and_uses_its_own_time_scaling():
    for vcase in validation_cases.CASES.values():
        for ref in vcase.references:
            t, y = ref.points()
            assert len(t) >= 5 and np.all(np.isfinite(t)), ref.data
    # the n^2 = 2 front: T = n t sqrt(g/a) = t sqrt(2 g/a); the square column: t sqrt(g/a)
    dam = validation_cases.get("dam-break")
    square = validation_cases.get("dam-break-square")
    assert dam.n_squared == 2.0 and square.n_squared == 1.0
    # scored front points stop before the far wall (Z < L/a = 4)
    table = next(r for r in dam.references if r.data.endswith("front_table"))
    assert table.points()[1].max() < 4.0


def test_dam_break_front_series_starts_at_z_one_and_uses_t_sqrt_2g_over_a():
    vcase = validation_cases.get("dam-break")
    rec = run_validation(vcase, 6, t_end=0.02)
    front = rec.series["front"]
    assert front.y[0] == pytest.approx(1.0)
    assert front.t[-1] == pytest.approx(rec.t * math.sqrt(2.0 * G / vcase.length))
    assert rec.fault is None and rec.steps > 0


def test_taylor_green_validation_run_scores_its_decay_rate():
    rec = run_validation(validation_cases.get("taylor-green"), 12, t_end=0.3)
    rate = rec.metrics["decay rate: simulated [1/s]"]
    assert rec.metrics["decay rate: exact [1/s]"] == pytest.approx(8 * math.pi**2 / 100)
    assert 0.0 < rate < 10.0  # decays, at a finite rate
    assert rec.metrics["decay rate: relative error"] == pytest.approx(
        abs(rate / (8 * math.pi**2 / 100) - 1.0))


def test_validation_command_writes_table_csv_json_and_figure(tmp_path):
    out, figures = tmp_path / "results", tmp_path / "figures"
    validation.main(["taylor-green", "--resolutions", "12,14,16", "--t-end", "0.1",
                     "--out", str(out), "--figures", str(figures)])
    stem = out / "validation-taylor-green-reference-float64"
    table = stem.with_suffix(".md").read_text()
    assert "Observed order" in table and "| 16 |" in table
    assert stem.with_suffix(".csv").read_text().count("\n") == 4
    assert (figures / "validation-taylor-green.png").stat().st_size > 10_000
    validation.main(["taylor-green", "--plot-only", "--out", str(out), "--figures",
                     str(figures)])  # redraws from the JSON
    validation.main(["summary", "--out", str(out)])
    summary = (out / "validation-summary-reference-float64.md").read_text()
    _, setting = validation.recommended_overrides("taylor-green")
    assert f"| taylor-green | {setting} | decay rate: relative error | 12, 14, 16 |" in summary


def test_validation_runs_the_sweeps_recommended_setting_unless_told_the_default(tmp_path):
    """The scheme is fixed per case before comparing: the committed sweep's recommended
    setting (stated in the table), or with --scheme default the case's defaults alone, into
    files of their own."""
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    (sweeps / "sweep-taylor-green-reference.json").write_text(json.dumps(
        {"recommended": {"setting": "CFL 0.4", "overrides": {"cfl": 0.4}}}))
    assert validation.recommended_overrides("taylor-green", sweeps) == ({"cfl": 0.4}, "CFL 0.4")
    assert validation.recommended_overrides("hydrostatic", sweeps)[0] == {}
    out, figures = tmp_path / "results", tmp_path / "figures"
    validation.main(["taylor-green", "--resolutions", "12,14", "--t-end", "0.05", "--scheme",
                     "default", "--out", str(out), "--figures", str(figures)])
    table = (out / "validation-taylor-green-reference-float64-default.md").read_text()
    assert "recommended setting" not in table
    assert (figures / "validation-taylor-green-default.png").is_file()
    assert not (out / "validation-taylor-green-reference-float64.md").exists()


def test_validation_dry_run_estimates_without_running(capsys):
    validation.main(["hydrostatic", "--dry-run", "--backend", "gpu"])
    text = capsys.readouterr().out
    assert "particles" in text and "s in all" in text


def test_bad_resolutions_name_the_option():
    with pytest.raises(ValueError, match="--resolutions='1,x'"):
        validation.parse_resolutions("1,x", (10,))


@pytest.mark.gpu
def test_gpu_validation_run_matches_the_reference_in_float64():
    """The same Taylor-Green validation run on both backends (float64) scores the same."""
    vcase = validation_cases.get("taylor-green")
    ref = run_validation(vcase, 16, "reference", t_end=0.2)
    gpu = run_validation(vcase, 16, "gpu", "float64", t_end=0.2)
    # the GPU reads its clock every few steps, so a sample may land a step later: the
    # fitted rate moves by far less than the 2% target, not by nothing
    assert gpu.fault is None and abs(gpu.steps - ref.steps) <= 1
    assert gpu.metrics["decay rate: simulated [1/s]"] == pytest.approx(
        ref.metrics["decay rate: simulated [1/s]"], rel=1e-3)


@pytest.mark.gpu
def test_gpu_dam_break_front_matches_the_reference_in_float32():
    vcase = validation_cases.get("dam-break")
    ref = run_validation(vcase, 10, "reference", t_end=0.1)
    gpu = run_validation(vcase, 10, "gpu", "float32", t_end=0.1)
    a = vcase.length
    dx = a / 10
    front_ref, front_gpu = ref.series["front"], gpu.series["front"]
    end = min(front_ref.t[-1], front_gpu.t[-1])
    t = front_ref.t[front_ref.t <= end]
    z_gpu = np.interp(t, front_gpu.t, front_gpu.y)
    z_ref = np.interp(t, front_ref.t, front_ref.y)
    assert np.max(np.abs(z_ref - z_gpu)) * a < 0.05 * dx


def test_sweep_changes_one_option_at_a_time_around_the_default():
    from benchmarks import sweep

    vcase = validation_cases.get("taylor-green")
    runs = sweep.plan(vcase, "reference", [20, 30, 40], 30, ["float64"], None)
    resolution_runs = [r for r in runs if r["group"].startswith("resolution")]
    variants = [r for r in runs if not r["group"].startswith("resolution")]
    assert [r["resolution"] for r in resolution_runs] == [20, 30, 40]
    assert all(r["overrides"] == {} for r in resolution_runs)
    assert all(len(r["overrides"]) == 1 and r["resolution"] == 30 for r in variants)
    assert not any("alpha" in r["overrides"] for r in variants)  # laminar case: alpha is 0


def test_sweep_recommends_the_lowest_error_within_the_wall_time_allowance():
    from benchmarks import sweep

    vcase = validation_cases.get("dam-break")

    def point(label, overrides, wall, error):
        return {"label": label, "overrides": overrides, "wall_time": wall, "error": error,
                "resolution": 15, "precision": "float64"}

    points = [point("default", {}, 1.0, 0.12), point("cheap", {"cfl": 0.4}, 0.5, 0.11),
              point("best but slow", {"cfl": 0.1}, 2.0, 0.05)]
    rec = sweep.recommend(vcase, points, 15, "float64")
    assert rec["setting"] == "cheap" and rec["overrides"] == {"cfl": 0.4}


@pytest.mark.slow  # ~17 s: with the slow tests, out of the README's 5 minutes
def test_sweep_command_writes_table_and_pareto_figure(tmp_path):
    from benchmarks import sweep

    sweep.main(["dam-break", "--resolutions", "6,8", "--only", "resolution,cfl", "--out",
                str(tmp_path), "--figures", str(tmp_path)])
    table = (tmp_path / "sweep-dam-break-reference.md").read_text()
    assert "Recommended setting for dam-break" in table and "CFL 0.4" in table
    assert (tmp_path / "pareto-dam-break.png").stat().st_size > 10_000
    # --merge adds a variant to the saved runs without running them again
    sweep.main(["dam-break", "--resolutions", "6,8", "--only", "delta", "--merge", "--out",
                str(tmp_path), "--figures", str(tmp_path)])
    table = (tmp_path / "sweep-dam-break-reference.md").read_text()
    assert "CFL 0.4" in table and "delta as published (Molteni)" in table
    assert table.count("| resolution (float64) | a/dx=6") == 1


def test_sweep_keeps_the_default_where_a_variant_only_ties_it():
    """A variant within 2% of the default's error (a time step that moves the front by a
    millionth) is not recommended over it; one 3% better is."""
    from benchmarks import sweep

    vcase = validation_cases.get("dam-break")

    def point(label, overrides, error):
        return {"label": label, "overrides": overrides, "wall_time": 1.0, "error": error,
                "resolution": 15, "precision": "float64"}

    tied = [point("default", {}, 0.07042216), point("CFL 0.4", {"cfl": 0.4}, 0.07042039)]
    assert sweep.recommend(vcase, tied, 15, "float64")["setting"] == "case default"
    better = [*tied, point("alpha 0.1", {"alpha": 0.1}, 0.0683)]
    assert sweep.recommend(vcase, better, 15, "float64")["overrides"] == {"alpha": 0.1}
