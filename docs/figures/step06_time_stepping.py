"""Step 6: the adaptive time step of a dam break and which limit sets it, and the surge front
under the two integrators.

python docs/figures/step06_time_stepping.py   (writes step06_time_stepping.png)
"""

import math

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph import Simulation, cases
from twinsph.reference.advect import fluid_time_step

A, T_END = 0.146, 0.4  # column width [m], simulated time [s]
fig, (ax_dt, ax_front) = plt.subplots(1, 2, figsize=(10, 3.3), layout="constrained")
for integrator, style in (("verlet", "-"), ("predictor-corrector", "--")):
    sim = Simulation(cases.get("dam-break", dim=2, dx=A / 12, integrator=integrator),
                     backend="reference")
    t, dt, dt_f, dt_cv, front, steps = [], [], [], [], [], []
    while sim.t < T_END:
        sim.run(T_END, max_steps=1, progress=False)
        f, cv = fluid_time_step(sim.backend.acc, sim.backend.visc_max,
                                sim.backend.particles.kind, sim.backend.phys)
        t.append(sim.t)
        dt.append(sim.dt)
        dt_f.append(sim.params.cfl * f)
        dt_cv.append(sim.params.cfl * cv)
        front.append(sim.backend.front_position())
        steps.append(sim.steps)
    label = f"{integrator} ({sim.steps} steps, {sim.plan.evaluations_per_step} eval./step)"
    ax_dt.plot(t, np.array(dt) * 1e6, style, color="k", lw=1.2, label=f"dt, {integrator}")
    if integrator == "verlet":
        ax_dt.plot(t, np.array(dt_f) * 1e6, color="C0", lw=0.8, label="CFL sqrt(h/|a|max)")
        ax_dt.plot(t, np.array(dt_cv) * 1e6, color="C1", lw=0.8,
                   label="CFL h/(c0 + max|μ|)")
    scale = math.sqrt(2 * 9.81 / A)
    ax_front.plot(np.array(t) * scale, np.array(front) / A, style, label=label)
ax_dt.set(xlabel="t [s]", ylabel="time step [μs]", title="dt = CFL min(dt_f, dt_cv)", yscale="log",
          ylim=(50, 2e4))
ax_dt.legend(fontsize=7)
ax_front.set(xlabel="T = t sqrt(2g/a)", ylabel="Z = front x / a",
             title="surge front, the two integrators")
ax_front.legend(fontsize=7)
finish(fig, "step06_time_stepping")
