"""Step 3: density by summation against continuity at the start of a dam break, and the
pressure field with and without delta-SPH a little later.

python docs/figures/step03_density.py   (writes step03_density.png)
"""

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph import Simulation, cases
from twinsph.particles import FLUID

A = 0.146  # column width [m]
DX = A / 12

fig, axes = plt.subplots(1, 3, figsize=(10, 3.2), layout="constrained",
                         gridspec_kw={"width_ratios": [0.8, 1.3, 1.3]})
ax = axes[0]
for method, style in (("continuity", "o"), ("summation", "x")):
    # summation runs with the poster's walls: the layers that carry pressure are not in the
    # summed density
    scene = cases.get("dam-break", dim=2, dx=DX, density_method=method, boundary="repulsive")
    sim = Simulation(scene, backend="reference")
    pt = sim.backend.particles
    column = (pt.kind == FLUID) & (np.abs(pt.x[:, 0] - 0.5 * A) < 0.5 * DX + 1e-9)
    ax.plot(pt.rho[column] / 1000.0 - 1.0, pt.x[column, 1] / A, style, ms=4,
            label=f"{method} (t = 0)")
ax.set(xlabel="ρ/ρ0 − 1", ylabel="y / a", title="a column's density at t = 0")
ax.legend(fontsize=7)

T = 0.2  # [s]
for ax, delta in zip(axes[1:], (0.0, 0.1), strict=True):
    sim = Simulation(cases.get("dam-break", dim=2, dx=DX, delta=delta), backend="reference")
    sim.run(T, progress=False)
    pt = sim.backend.particles
    fluid = pt.kind == FLUID
    shown = ax.scatter(pt.x[fluid, 0] / A, pt.x[fluid, 1] / A, c=pt.p[fluid] / 1000.0, s=9,
                       cmap="viridis", vmin=-0.5, vmax=2.5)
    ax.set(xlim=(0, 3.3), ylim=(0, 1.6), xlabel="x / a",
           title=f"pressure at t = {T} s, δ = {delta}")
fig.colorbar(shown, ax=axes[1:], shrink=0.9, label="p [kPa]")
finish(fig, "step03_density")
