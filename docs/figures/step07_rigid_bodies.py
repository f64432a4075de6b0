"""Step 7: a half-buoyant cylinder entering still water (the water-entry case at a coarse
spacing): the body's penetration against the experiment, and the force the particles sum up.

python docs/figures/step07_rigid_bodies.py   (writes step07_rigid_bodies.png)
"""

import math

import matplotlib.pyplot as plt
import numpy as np
from figure_common import ROOT, finish

from twinsph import cases, simulate
from twinsph.particles import BODY, FLUID

D, G = 0.11, 9.81
DX = D / 8
t_end = cases.suggested_t_end("water-entry")
result = simulate(cases.get("water-entry", dim=2, dx=DX), backend="reference", t_end=t_end,
                  progress=False, sample_interval=t_end / 100)
series = result.bodies
T = series["t"] * math.sqrt(G / D)
penetration = (series["center"][0, 0, 1] - series["center"][:, 0, 1]) / D  # (S, body, axis)
data = np.genfromtxt(ROOT / "twinsph/data/water_entry_cylinder_rho500_penetration_experiment.csv",
                     delimiter=",", comments="#", skip_header=1, usecols=(0, 1))

fig, (ax_y, ax_f, ax_snap) = plt.subplots(1, 3, figsize=(10, 3.1), layout="constrained")
ax_y.plot(T, penetration, label=f"twinsph, dx = D/8 ({result.particle_counts['total']} particles)")
ax_y.plot(data[:, 0], data[:, 1], "ko", ms=3, label="experiment (Greenhow & Lin 1983)")
ax_y.set(xlabel="T = t sqrt(g/D)", ylabel="Y = penetration / D", title="the centre's path")
ax_y.legend(fontsize=7)
ax_f.plot(T, series["force"][:, 0, 1], label="Σ_k m_k f_k (fluid), y")
ax_f.plot(T, series["force"][:, 0, 0], label="Σ_k m_k f_k (fluid), x")
ax_f.set(xlabel="T = t sqrt(g/D)", ylabel="force per metre [N/m]",
         title="force summed over the body's particles")
ax_f.legend(fontsize=7)
fluid, body = result.kind == FLUID, result.kind == BODY
ax_snap.scatter(*result.x[fluid].T, s=2, c=result.p[fluid], cmap="viridis")
ax_snap.plot(*result.x[body].T, ".", color="C3", ms=3)
ax_snap.set(aspect="equal", xlim=(0.2, 0.8), ylim=(0.0, 0.45), xticks=[], yticks=[],
            title=f"t = {result.t:.2f} s")
finish(fig, "step07_rigid_bodies")
