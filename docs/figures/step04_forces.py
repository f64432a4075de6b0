"""Step 4: the forces on a still column at t = 0, and the Taylor-Green vortex decaying under
laminar viscosity and under artificial viscosity of the same equivalent nu.

python docs/figures/step04_forces.py   (writes step04_forces.png)
"""

import math

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish
from matplotlib.colors import LogNorm

from twinsph import Simulation, cases
from twinsph.particles import FLUID

fig, (ax_a, ax_tg) = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")

# a still column: the pressure gradient should hold the fluid against gravity
sim = Simulation(cases.get("hydrostatic", dim=2, dx=0.5 / 12), backend="reference")
pt = sim.backend.particles
fluid = pt.kind == FLUID
acc = np.linalg.norm(sim.backend.acc[fluid], axis=1) / 9.81
shown = ax_a.scatter(pt.x[fluid, 0], pt.x[fluid, 1], c=acc, s=14, cmap="magma_r",
                     norm=LogNorm(0.005, 2.0))
ax_a.plot(*pt.x[pt.kind == 1].T, ".", color="0.5", ms=3, label="wall particles")
ax_a.set(aspect="equal", xlabel="x [m]", ylabel="y [m]",
         title="still water at t = 0: |dv/dt| / g")
ax_a.legend(fontsize=7, loc="upper right")
fig.colorbar(shown, ax=ax_a, shrink=0.8, extend="max")

# Taylor-Green, Re = 100 (nu = 0.01 m^2/s) at 20 x 20: laminar viscosity, then artificial
# viscosity with the same equivalent nu = alpha h c0 / 8 (2D; docs/theory.md section 4)
T_END, DX = 1.0, 1.0 / 20
info = cases.info("taylor-green")
nu = info.scheme["nu"]
h = 1.5 * DX
alpha_equivalent = 8.0 * nu / (h * info.c0)
runs = {"laminar ν = 0.01": {}, f"artificial α = {alpha_equivalent:.3f}": {"nu": 0.0,
                                                                         "alpha": alpha_equivalent}}
for label, overrides in runs.items():
    sim = Simulation(cases.get("taylor-green", dim=2, dx=DX, **overrides), backend="reference")
    times, peaks = [], []
    while sim.t < T_END:
        sim.run(T_END, max_steps=20, progress=False)
        times.append(sim.t)
        peaks.append(np.abs(sim.backend.particles.v).max())
    ax_tg.semilogy(times, peaks, label=label)
t = np.linspace(0, T_END, 50)
ax_tg.semilogy(t, np.exp(-8 * math.pi**2 * nu * t), "k--", label="exp(−8π²νt), analytic")
ax_tg.set(xlabel="t [s]", ylabel="max |v| / U", title="Taylor-Green vortex, Re = 100, 20 × 20")
ax_tg.legend(fontsize=7)
finish(fig, "step04_forces")
