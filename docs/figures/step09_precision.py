"""Step 9: what float32 loses, on the CPU with NumPy: a pair's separation far from the
origin, and the Tait pressure of a density rounded to float32.

python docs/figures/step09_precision.py   (writes step09_precision.png)
"""

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph import cases

fig, (ax_r, ax_p) = plt.subplots(1, 2, figsize=(10, 3.2), layout="constrained")

# r_ab = x_a - x_b of two particles dx apart, at a distance X from the origin
dx = 0.005  # [m]
X = np.logspace(-2, 2, 200)
rng = np.random.default_rng(1)
for angle in rng.uniform(0, np.pi / 2, 3):
    xa = X[:, None] * np.array([np.cos(angle), np.sin(angle)])
    xb = xa + dx * np.array([np.cos(2 * angle), np.sin(2 * angle)])
    r64 = np.linalg.norm(xa - xb, axis=1)
    r32 = np.linalg.norm(xa.astype(np.float32) - xb.astype(np.float32), axis=1)
    ax_r.loglog(X, np.abs(r32 - r64) / r64 + 1e-12, ".", ms=2)
ax_r.loglog(X, np.finfo(np.float32).eps * X / dx, "k--", label="ε₃₂ X / dx")
ax_r.set(xlabel="distance from the origin X [m]", ylabel="|r₃₂ − r₆₄| / r",
         title=f"a pair dx = {dx} m apart, in float32", ylim=(1e-9, 1e-1))
ax_r.legend(fontsize=7)

# p = B [(rho/rho0)^gamma - 1] with rho held in float32: the hydrostatic case
info = cases.info("hydrostatic")
scene = cases.get("hydrostatic")
params = scene.resolve()
depth = info.parameters["water_depth"][0]
rho0, gamma, B = params.rho0, params.gamma, params.B
scale = rho0 * 9.81 * depth  # rho0 g H [Pa]
rho = rho0 * (1.0 + np.linspace(0.0, 0.01, 2001))
p64 = B * ((rho / rho0) ** gamma - 1.0)
rho32 = rho.astype(np.float32)
p32 = np.float32(B) * ((rho32 / np.float32(rho0)) ** np.float32(gamma) - np.float32(1.0))
ax_p.plot(rho / rho0 - 1.0, np.abs(p32.astype(np.float64) - p64) / scale, ".", ms=1.5)
ax_p.axhline(gamma * B / rho0 * rho0 * np.finfo(np.float32).eps / scale, color="k", ls="--",
             label="γ B ε₃₂ / (ρ0 g H)")
ax_p.set(xlabel="ρ/ρ0 − 1", ylabel="|p₃₂ − p₆₄| / (ρ0 g H)", yscale="log",
         title=f"Tait pressure in float32 (hydrostatic case, c0 = {params.c0:.1f} m/s)")
ax_p.legend(fontsize=7)
finish(fig, "step09_precision")
