"""Step 8: a whole 2D dam break (Koshizuka & Oka's column, n^2 = 2), the poster's picture:
the fluid coloured by pressure at four times.

python docs/figures/step08_dam_break.py   (writes step08_dam_break.png)
"""

import matplotlib.pyplot as plt
from figure_common import finish

from twinsph import Simulation, cases
from twinsph.particles import FLUID, WALL

A = 0.146  # column width a [m]
TIMES = (0.0, 0.15, 0.3, 0.6)  # [s]
sim = Simulation(cases.get("dam-break", dim=2, dx=A / 15), backend="reference")
fig, axes = plt.subplots(1, len(TIMES), figsize=(10, 2.6), layout="constrained", sharey=True)
for ax, t in zip(axes, TIMES, strict=True):
    sim.run(t, progress=False)
    pt = sim.backend.particles
    fluid = pt.kind == FLUID
    shown = ax.scatter(pt.x[fluid, 0], pt.x[fluid, 1], c=pt.p[fluid] / 1000.0, s=2.5,
                       cmap="coolwarm", vmin=0.0, vmax=3.0)
    ax.plot(*pt.x[pt.kind == WALL].T, ",", color="0.4")
    ax.set(aspect="equal", xlim=(-0.02, 0.6), ylim=(-0.02, 0.4), title=f"t = {sim.t:.2f} s",
           xlabel="x [m]")
axes[0].set_ylabel("y [m]")
fig.colorbar(shown, ax=axes, shrink=0.8, label="p [kPa]")
finish(fig, "step08_dam_break")
