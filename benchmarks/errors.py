"""Error measures of the validation (issue 4), each at the data's own times, no time shift.

The simulated series is interpolated linearly at the data's times; a data time outside the
simulated range gets NaN (and is left out of a mean, counted in `points`). The measures:

- `front_error`: mean relative error of Z = x/a, and beside it that of Z - 1 (the distance
  travelled), over the points where the experiment is valid (PySPH's dam_break_2d measure);
- `curve_error`: for curves that start at or cross zero (penetration depth, wall pressure),
  mean |sim - data| over the largest measured |value|, with the peak's value and time of
  the data and of the simulation (over the data's time range);
- `hydrostatic_error`: the largest error over the probes divided by rho0 g H;
- `observed_orders`: the order of convergence p in e ~ dx^p between successive resolutions,
  and the least-squares slope of log e against log dx over all of them.
"""

from __future__ import annotations

import math

import numpy as np


def at_data_times(t_sim, y_sim, t_data) -> np.ndarray:
    """The simulated series (t_sim, y_sim) interpolated linearly at t_data; NaN outside the
    simulated time range or where the simulated value is NaN."""
    t_sim, y_sim = np.asarray(t_sim, float), np.asarray(y_sim, float)
    t_data = np.asarray(t_data, float)
    good = np.isfinite(t_sim) & np.isfinite(y_sim)
    t_sim, y_sim = t_sim[good], y_sim[good]
    out = np.full(t_data.shape, np.nan)
    if len(t_sim) < 2:
        return out
    inside = (t_data >= t_sim[0]) & (t_data <= t_sim[-1])
    out[inside] = np.interp(t_data[inside], t_sim, y_sim)
    return out


def mean_relative_error(sim, data) -> tuple[float, int]:
    """(mean of |sim - data| / |data| over the points where sim is known, their count)."""
    sim, data = np.asarray(sim, float), np.asarray(data, float)
    known = np.isfinite(sim) & (data != 0)
    if not known.any():
        return math.nan, 0
    return float(np.mean(np.abs(sim[known] - data[known]) / np.abs(data[known]))), int(known.sum())


def front_error(t_sim, z_sim, t_data, z_data) -> dict[str, float]:
    """Surge-front errors: {'Z': mean rel. error of Z, 'Z-1': of Z - 1, 'points': n}.

    All arguments in the data's scaled variables (T, Z); the caller picks the valid points."""
    z_at = at_data_times(t_sim, z_sim, t_data)
    err_z, n = mean_relative_error(z_at, z_data)
    err_z1, _ = mean_relative_error(z_at - 1.0, np.asarray(z_data, float) - 1.0)
    return {"Z": err_z, "Z-1": err_z1, "points": n}


def curve_error(t_sim, y_sim, t_data, y_data) -> dict[str, float]:
    """Error of a curve through zero: {'error': mean |sim - data| / max |data|, 'points',
    'peak_data', 'peak_time_data', 'peak_sim', 'peak_time_sim'} (peaks of the signed value,
    the simulation's over the data's time range)."""
    t_data, y_data = np.asarray(t_data, float), np.asarray(y_data, float)
    y_at = at_data_times(t_sim, y_sim, t_data)
    known = np.isfinite(y_at)
    scale = float(np.max(np.abs(y_data)))
    out = {"error": math.nan, "points": int(known.sum())}
    if known.any() and scale > 0:
        out["error"] = float(np.mean(np.abs(y_at[known] - y_data[known])) / scale)
    i = int(np.argmax(y_data))
    out["peak_data"], out["peak_time_data"] = float(y_data[i]), float(t_data[i])
    t_sim, y_sim = np.asarray(t_sim, float), np.asarray(y_sim, float)
    window = (t_sim >= t_data.min()) & (t_sim <= t_data.max()) & np.isfinite(y_sim)
    if window.any():
        j = int(np.argmax(np.where(window, y_sim, -np.inf)))
        out["peak_sim"], out["peak_time_sim"] = float(y_sim[j]), float(t_sim[j])
    else:
        out["peak_sim"] = out["peak_time_sim"] = math.nan
    return out


def hydrostatic_error(p_probes, p_exact, rho0_g_h: float) -> float:
    """max over probes |p - p_exact| / (rho0 g H); NaN if a probe read NaN (no fluid there)."""
    diff = np.abs(np.asarray(p_probes, float) - np.asarray(p_exact, float))
    return float(np.max(diff) / rho0_g_h) if np.all(np.isfinite(diff)) else math.nan


def observed_orders(dx, errors) -> dict[str, object]:
    """Observed order p of e ~ dx^p: {'pairwise': [p between successive dx], 'fit': slope}.

    `dx` and `errors` in the same order; NaN where an error is NaN or zero."""
    dx, errors = np.asarray(dx, float), np.asarray(errors, float)
    pairwise = []
    for i in range(len(dx) - 1):
        e0, e1 = errors[i], errors[i + 1]
        if e0 > 0 and e1 > 0 and dx[i] != dx[i + 1]:
            pairwise.append(float(math.log(e0 / e1) / math.log(dx[i] / dx[i + 1])))
        else:
            pairwise.append(math.nan)
    good = np.isfinite(errors) & (errors > 0)
    fit = math.nan
    if good.sum() >= 2 and len(set(dx[good])) >= 2:
        fit = float(np.polyfit(np.log(dx[good]), np.log(errors[good]), 1)[0])
    return {"pairwise": pairwise, "fit": fit}


def pareto_front(costs, errors) -> np.ndarray:
    """Indices of the runs no other run beats on both cost and error (lower is better),
    sorted by cost; runs with a NaN error are never on the front."""
    costs, errors = np.asarray(costs, float), np.asarray(errors, float)
    order = [i for i in np.argsort(costs, kind="stable") if np.isfinite(errors[i])]
    front, best = [], math.inf
    for i in order:
        if errors[i] < best:
            front.append(int(i))
            best = errors[i]
    return np.asarray(front, dtype=int)
