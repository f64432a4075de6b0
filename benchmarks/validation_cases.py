"""The validation cases of issue 4: what each runs, what it reads off, how it is scored.

A `ValidationCase` turns a resolution (particle spacings across the case's length scale)
into a scene, samples the quantities the data hold, rescales them the way each data file
states (docs/theory.md section 10), and scores them with `benchmarks.errors`. The scheme's
parameters are fixed per case (`scheme`, the same at every resolution): nothing is tuned to
the data.

Cases (names as `python -m benchmarks.validation CASE` takes them):

- ``dam-break``: Martin & Moyce (1952) n^2 = 2 column in the Koshizuka & Oka tank (a =
  0.146 m, H = 2a, L = 4a): front Z = x/a against T = t sqrt(2 g/a) (= n t sqrt(g/a)),
  scored against the a = 2.25 in table and the a = 1.125 in digitisation over the points
  with Z < L/a (before the experimental front reaches the far wall); residual height
  eta = h/(2a) at the back wall against tau = t sqrt(g/a) for tau < 6 (before the bore
  reflected from the far wall comes back); Koshizuka & Oka's two
  digitisations plotted beside, not scored;
- ``dam-break-square``: the square column (n^2 = 1, L = 6a): front against T = t sqrt(g/a)
  and residual height eta = h/a;
- ``buchner``: Buchner (2002) wall pressure (H = 0.6 m, a = 2H, L = 5.366 H): probes on the
  impact wall at y = 0.16 m (P1) and 0.584 m (P2), where the data files put the sensors, and
  at y = 0.2 H (PySPH's P1 probe, scored against PySPH's digitisation); P = p/(rho0 g H)
  against T = t sqrt(g/H);
- ``hydrostatic``: still water H = 1 m in a 2H tank for 10 s; probes on the floor and on
  both side walls against rho0 g (H - y);
- ``taylor-green``: 2D vortex at Re = 100: decay rate of the amplitude U(t) = sqrt(4 E/M)
  (E the kinetic energy, M the mass; docs/theory.md section 9: E/M = U^2/4 exp(2bt)) against
  b = -8 pi^2 nu / L^2, and the amplitude itself against U exp(bt);
- ``water-entry``: half-buoyant cylinder (rho 500, D = 0.11 m, 2.955 m/s) against Greenhow &
  Lin's penetration depth Y = (y0 - y)/D against T = t sqrt(g/D).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from benchmarks import errors
from twinsph import cases, experiments
from twinsph.gauges import Gauges

G = 9.81  # the scenes' gravity [m/s^2]


@dataclass
class Series:
    """A sampled quantity in the data's scaled variables: time `t`, value `y`."""

    t: np.ndarray
    y: np.ndarray

    def to_json(self) -> dict:
        return {"t": [float(f"{v:.7g}") for v in self.t], "y": [float(f"{v:.7g}") for v in self.y]}

    @classmethod
    def from_json(cls, d: dict) -> Series:
        return cls(np.asarray(d["t"], float), np.asarray(d["y"], float))


@dataclass(frozen=True)
class Reference:
    """One data set a case is compared with: which series of the run it belongs to, the
    data file (twinsph/data), its columns, and whether it is scored or only plotted."""

    series: str
    data: str
    t_column: str
    y_column: str
    label: str
    scored: bool = True
    y_below: float = math.inf  # keep only points with y < y_below (e.g. before the far wall)
    t_below: float = math.inf  # keep only points with t < t_below

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        table = experiments.load(self.data)
        t, y = table[self.t_column].astype(float), table[self.y_column].astype(float)
        keep = np.isfinite(t) & np.isfinite(y) & (y < self.y_below) & (t < self.t_below)
        if "check" in table.dtype.names and table["check"].dtype.kind not in "f":
            keep &= table["check"] == b"ok"
        return t[keep], y[keep]


@dataclass
class ValidationCase:
    """A validation case (see the module docstring). Subclasses fill in the hooks."""

    name: str
    case: str  # the twinsph case it runs
    case_params: dict  # the case's own parameters (geometry)
    length_label: str  # the length scale the resolution counts spacings across
    length: float  # [m]
    t_end: float  # simulated time [s]
    resolutions: dict  # backend -> default resolutions (spacings across `length`)
    references: tuple[Reference, ...] = ()
    scheme: dict = field(default_factory=dict)  # fixed scheme parameters (case defaults if {})
    primary: str = ""  # the metric the sweep and the convergence order use
    sample_count: int = 400  # samples over t_end
    plot_labels: dict = field(default_factory=dict)  # series -> (x label, y label)
    sweep_t_end: float | None = None  # the sweep's simulated time [s] (default t_end)
    sweep_skip: tuple = ()  # sweep options that do not apply to the case
    targets: tuple = ()  # (metric, largest allowed value) of issue 4, at the finest resolution

    def dx(self, resolution: int) -> float:
        return self.length / resolution

    def scene(self, resolution: int, overrides: dict | None = None):
        """The case's scene at this resolution; `overrides` (the sweep's one-at-a-time
        changes) go on top of the fixed scheme."""
        scheme = {**self.scheme, **(overrides or {})}
        return cases.get(self.case, dim=2, dx=self.dx(resolution), **self.case_params, **scheme)

    def gauges(self, params) -> Gauges | None:
        return None

    def series(self, result, gauges: Gauges | None) -> dict[str, Series]:
        raise NotImplementedError

    def metrics(self, series: dict[str, Series]) -> dict[str, float]:
        """The case's errors; a reference's error is named '<series> vs <label>'."""
        out: dict[str, float] = {}
        for ref in self.references:
            if not ref.scored or ref.series not in series:
                continue
            s = series[ref.series]
            t_data, y_data = ref.points()
            for key, value in self.score(ref, s, t_data, y_data).items():
                out[f"{ref.series} vs {ref.label}: {key}"] = value
        return out

    def score(self, ref: Reference, s: Series, t_data, y_data) -> dict[str, float]:
        raise NotImplementedError


def _gauge_column(gauges: Gauges, result, index: int) -> np.ndarray:
    return np.asarray(result.gauges[gauges.columns()[index]], float)


# --------------------------------------------------------------------------- dam break
@dataclass
class DamBreak(ValidationCase):
    """Front and residual height of a collapsing column (Martin & Moyce 1952).

    The front is the largest x of a fluid particle with 3 or more fluid neighbours (the
    backends' `front_position`) plus dx/2, the edge of that particle's volume (as the
    column-height gauge adds dx/2 on top), so that Z = 1 at t = 0 at every resolution."""

    n_squared: float = 2.0

    def gauges(self, params) -> Gauges:
        # the column against the back wall: the gauge's window |x - dx| < dx holds the two
        # lattice columns next to the wall (the wall's repulsion moves the first one off
        # x = dx/2 at once, so a window at x = 0 loses it)
        return Gauges(height_at=[params.dx])

    def series(self, result, gauges) -> dict[str, Series]:
        a, dx = self.length, result.params.dx
        front_t = np.asarray(result.front["t"])
        out = {
            "front": Series(math.sqrt(self.n_squared) * front_t * math.sqrt(G / a),
                            (np.asarray(result.front["x"]) + 0.5 * dx) / a),
        }
        if result.gauges:
            t = np.asarray(result.gauges["t [s]"])
            out["height"] = Series(t * math.sqrt(G / a),
                                   _gauge_column(gauges, result, 3) / (self.n_squared * a))
        return out

    def score(self, ref, s, t_data, y_data):
        if ref.series == "front":
            return errors.front_error(s.t, s.y, t_data, y_data)
        z_at = errors.at_data_times(s.t, s.y, t_data)
        err, n = errors.mean_relative_error(z_at, y_data)
        return {"eta": err, "points": n}


def dam_break_n2() -> DamBreak:
    a = 0.146
    length_over_a = 4.0
    return DamBreak(
        name="dam-break",
        case="dam-break",
        case_params={"preset": "martin-moyce"},
        length_label="a",
        length=a,
        # the scored height data reach tau = 5.25; the far wall is reached near T = 3
        t_end=6.5 * math.sqrt(a / G),
        resolutions={"reference": (10, 15, 20), "gpu": (25, 50, 100)},
        references=(
            Reference("front", "martin_moyce_1952_n2_2_a2.25in_front_table", "T", "Z",
                      "M&M table a=2.25in", y_below=length_over_a),
            Reference("front", "martin_moyce_1952_n2_2_a1.125in_front_digitised_pysph", "T", "Z",
                      "M&M digitised a=1.125in", y_below=length_over_a),
            Reference("front", "koshizuka_oka_1996_front_pysph", "T", "Z",
                      "K&O (PySPH digitisation)", scored=False),
            Reference("front", "dualsphysics_koshizuka_oka_1996_front", "T", "Z",
                      "K&O (DualSPHysics file)", scored=False),
            # M&M's channel was long; in this 4a tank the bore reflected from the far wall
            # is back at the back wall near tau = 6.5 (measured at a/20), so later points
            # (tau = 7.4) are left out
            Reference("height", "martin_moyce_1952_n2_2_a2.25in_height_table", "tau", "eta",
                      "M&M table a=2.25in", t_below=6.0),
        ),
        primary="front vs M&M table a=2.25in: Z",
        targets=(("front vs M&M table a=2.25in: Z", 0.05),
                 ("front vs M&M digitised a=1.125in: Z", 0.05)),
        sweep_t_end=3.7 / math.sqrt(2.0 * G / a),  # the front data (T <= 3.6) only
        plot_labels={"front": ("T = t sqrt(2g/a)", "Z = x/a"),
                     "height": ("tau = t sqrt(g/a)", "eta = h/(2a)")},
    )


def dam_break_square() -> DamBreak:
    a = 0.146
    return DamBreak(
        name="dam-break-square",
        case="dam-break",
        case_params={"preset": "square"},
        length_label="a",
        length=a,
        t_end=6.5 * math.sqrt(a / G),  # the height data reach tau = 6.3
        resolutions={"reference": (10, 15, 20), "gpu": (25, 50, 100)},
        references=(
            Reference("front", "martin_moyce_1952_n2_1_front_square_jaxsph", "T", "Z",
                      "M&M square (jax-sph)", y_below=6.0),
            Reference("height", "martin_moyce_1952_n2_1_height_square_jaxsph", "tau", "eta",
                      "M&M square (jax-sph)"),
        ),
        n_squared=1.0,
        primary="front vs M&M square (jax-sph): Z",
        sweep_t_end=3.4 * math.sqrt(a / G),  # the front data (T <= 3.32) only
        plot_labels={"front": ("T = t sqrt(g/a)", "Z = x/a"),
                     "height": ("tau = t sqrt(g/a)", "eta = h/a")},
    )


# --------------------------------------------------------------------------- Buchner
@dataclass
class Buchner(ValidationCase):
    """Wall pressure on the impact wall (Buchner 2002), Shepard-interpolated at the wall."""

    probe_heights: dict = field(default_factory=dict)  # series name -> y [m]

    def probes(self):
        wall_x = self.case_params["tank_length"]
        return {name: (wall_x, y) for name, y in self.probe_heights.items()}

    def gauges(self, params) -> Gauges:
        return Gauges(pressure_points=list(self.probes().values()))

    def series(self, result, gauges):
        H = self.length
        t = np.asarray(result.gauges["t [s]"]) * math.sqrt(G / H)
        scale = result.params.rho0 * G * H
        # a probe with no fluid within 2h reads NaN: it is dry, at atmospheric pressure 0
        return {name: Series(t, np.nan_to_num(_gauge_column(gauges, result, 3 + i)) / scale)
                for i, name in enumerate(self.probe_heights)}

    def score(self, ref, s, t_data, y_data):
        return errors.curve_error(s.t, s.y, t_data, y_data)


def buchner() -> Buchner:
    H = 0.6
    return Buchner(
        name="buchner",
        case="dam-break",
        case_params={"preset": "buchner", "tank_length": 5.366 * H},
        length_label="H",
        length=H,
        t_end=7.6 * math.sqrt(H / G),  # the data reach T = 7.5
        resolutions={"reference": (10, 15, 20), "gpu": (25, 50, 100)},
        references=(
            Reference("P1 (y=0.16 m)", "buchner_2002_pressure_P1_trixiparticles", "T", "P",
                      "Buchner P1 (TrixiParticles)"),
            Reference("P2 (y=0.584 m)", "buchner_2002_pressure_P2_trixiparticles", "T", "P",
                      "Buchner P2 (TrixiParticles)"),
            Reference("P1 (y=0.2H)", "buchner_2002_pressure_digitised_pysph", "T", "P",
                      "Buchner P1 (PySPH)"),
        ),
        probe_heights={"P1 (y=0.16 m)": 0.16, "P2 (y=0.584 m)": 0.584, "P1 (y=0.2H)": 0.2 * H},
        primary="P1 (y=0.16 m) vs Buchner P1 (TrixiParticles): error",
        sample_count=800,  # impact peaks last ~0.05 in T
        plot_labels={name: ("T = t sqrt(g/H)", "P = p/(rho0 g H)")
                     for name in ("P1 (y=0.16 m)", "P2 (y=0.584 m)", "P1 (y=0.2H)")},
    )


# --------------------------------------------------------------------------- hydrostatic
@dataclass
class Hydrostatic(ValidationCase):
    """Probes on the floor and the side walls against p = rho0 g (H - y)."""

    def probes(self) -> dict[str, tuple[float, float]]:
        H = self.length
        W = 2.0 * H
        out = {f"bottom x={f:g}W": (f * W, 0.0) for f in (0.25, 0.5, 0.75)}
        for side, x in (("left", 0.0), ("right", W)):
            out.update({f"{side} y={f:g}H": (x, f * H) for f in (0.25, 0.5, 0.75)})
        return out

    def gauges(self, params) -> Gauges:
        return Gauges(pressure_points=list(self.probes().values()))

    def series(self, result, gauges):
        t = np.asarray(result.gauges["t [s]"])
        scale = result.params.rho0 * G * self.length
        out = {name: Series(t, _gauge_column(gauges, result, 3 + i) / scale)
               for i, name in enumerate(self.probes())}
        out["lost"] = Series(t, np.asarray(result.gauges["particles lost"], float))
        return out

    def metrics(self, series):
        """Largest probe error over rho0 g H at the last sample ('t_end'), the worst of it
        over the second half of the run, and the error of each probe's mean over the last
        second (the pressure oscillates about its mean where the water is not still: the
        mean tells the bias from the oscillation), split by floor and side walls; particles
        lost."""
        H, probes = self.length, self.probes()
        t = series[next(iter(probes))].t
        late = t >= 0.5 * t[-1]
        last_second = t >= t[-1] - 1.0
        out = {}
        for group, names in (("all", list(probes)),
                             ("bottom", [n for n in probes if n.startswith("bottom")]),
                             ("side", [n for n in probes if not n.startswith("bottom")])):
            exact = np.array([1.0 - probes[n][1] / H for n in names])  # p / (rho0 g H)
            table = np.array([series[n].y for n in names])  # (probes, samples)
            per_time = [errors.hydrostatic_error(table[:, k], exact, 1.0)
                        for k in range(table.shape[1])]
            out[f"{group} probes: error at t_end"] = per_time[-1]
            out[f"{group} probes: worst error over t >= t_end/2"] = float(
                np.max(np.asarray(per_time)[late]))
            out[f"{group} probes: error of the last second's mean"] = errors.hydrostatic_error(
                table[:, last_second].mean(axis=1), exact, 1.0)
        out["particles lost"] = float(series["lost"].y[-1])
        return out


def hydrostatic() -> Hydrostatic:
    H = 1.0
    return Hydrostatic(
        name="hydrostatic",
        case="hydrostatic",
        case_params={"water_depth": H},
        length_label="H",
        length=H,
        t_end=10.0,
        resolutions={"reference": (10, 15, 20), "gpu": (16, 32, 64)},
        primary="all probes: error at t_end",
        targets=(("bottom probes: error at t_end", 0.01), ("particles lost", 0.0)),
        sweep_t_end=2.0,  # the sweep scores the probes at 2 s, not 10 s
        sample_count=200,
        plot_labels={"probe": ("t [s]", "p / (rho0 g H)")},
    )


# --------------------------------------------------------------------------- Taylor-Green
@dataclass
class TaylorGreen(ValidationCase):
    """Decay of the vortex's amplitude against exp(b t), b = -8 pi^2 nu / L^2."""

    reynolds: float = 100.0
    fit_from: float = 0.1  # [s]: the pressure field builds up in the first steps

    def gauges(self, params) -> Gauges:
        return Gauges()  # kinetic energy comes with every gauge row

    def series(self, result, gauges):
        L = self.length
        t = np.asarray(result.gauges["t [s]"])
        mass = result.params.rho0 * L * L  # the lattice fills the periodic square
        amplitude = np.sqrt(4.0 * np.asarray(result.gauges["kinetic energy [J]"]) / mass)
        return {"amplitude": Series(t, amplitude)}  # U = 1 m/s, L = 1 m: already scaled

    def decay_rate_exact(self) -> float:
        return 8.0 * math.pi**2 / self.reynolds  # -b for U = L = 1

    def metrics(self, series):
        s = series["amplitude"]
        fit = (s.t >= self.fit_from) & np.isfinite(s.y) & (s.y > 0)
        rate = -float(np.polyfit(s.t[fit], np.log(s.y[fit]), 1)[0]) if fit.sum() > 2 else np.nan
        exact = np.exp(-self.decay_rate_exact() * s.t)
        amp, _ = errors.mean_relative_error(s.y, exact)
        return {"decay rate: relative error": abs(rate / self.decay_rate_exact() - 1.0),
                "decay rate: simulated [1/s]": rate,
                "decay rate: exact [1/s]": self.decay_rate_exact(),
                "amplitude: mean relative error": amp}


def taylor_green() -> TaylorGreen:
    return TaylorGreen(
        name="taylor-green",
        case="taylor-green",
        case_params={},
        length_label="L",
        length=1.0,
        t_end=2.0,
        resolutions={"reference": (20, 30, 40), "gpu": (50, 100, 200)},
        primary="decay rate: relative error",
        targets=(("decay rate: relative error", 0.02),),
        sweep_skip=("alpha",),  # laminar viscosity; alpha is 0
        sample_count=200,
        plot_labels={"amplitude": ("t U/L", "U(t)/U")},
    )


# --------------------------------------------------------------------------- water entry
@dataclass
class WaterEntry(ValidationCase):
    """Penetration depth of the cylinder's centre below its starting height."""

    def series(self, result, gauges):
        D = self.length
        t = np.asarray(result.bodies["t"]) * math.sqrt(G / D)
        y = np.asarray(result.bodies["center"])[:, 0, 1]
        return {"penetration": Series(t, (y[0] - y) / D)}

    def score(self, ref, s, t_data, y_data):
        return errors.curve_error(s.t, s.y, t_data, y_data)


def water_entry() -> WaterEntry:
    D = 0.11
    return WaterEntry(
        name="water-entry",
        case="water-entry",
        case_params={"diameter": D, "body_density": 500.0, "entry_speed": 2.955},
        length_label="D",
        length=D,
        t_end=1.5 * math.sqrt(D / G),  # the experiment reaches T = 1.13
        resolutions={"reference": (10, 14, 20), "gpu": (20, 40, 80)},
        references=(
            Reference("penetration", "water_entry_cylinder_rho500_penetration_experiment", "T",
                      "Y", "Greenhow & Lin (experiment)"),
        ),
        primary="penetration vs Greenhow & Lin (experiment): error",
        targets=(("penetration vs Greenhow & Lin (experiment): error", 0.10),),
        sample_count=300,
        plot_labels={"penetration": ("T = t sqrt(g/D)", "Y = (y0 - y)/D")},
    )


CASES = {c.name: c for c in (dam_break_n2(), dam_break_square(), buchner(), hydrostatic(),
                             taylor_green(), water_entry())}


def get(name: str) -> ValidationCase:
    if name not in CASES:
        raise ValueError(f"case={name!r} is not valid: expected one of {', '.join(CASES)}")
    return CASES[name]
