"""Step 5: the Monaghan (2005) wall force against the distance from the wall, and along the
wall for a particle sliding past a row of wall particles.

python docs/figures/step05_walls.py   (writes step05_walls.png)
"""

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph.reference.arrays import SurfaceFrames
from twinsph.reference.boundary import boundary_strength

DX, H = 1.0, 1.5  # wall spacing and smoothing length, in units of dx
BETA = 1.0  # 0.02 c0^2, scaled out
# a straight wall along x at y = 0: wall particles k at x_k = k dx, normal +y
K = 9
wall_x = (np.arange(K) - K // 2) * DX
normal = np.tile([0.0, 1.0], (K, 1))
tangent1 = np.tile([1.0, 0.0], (K, 1))
tangent2 = np.zeros((K, 2))
spacing = np.full((K, 2), DX)
curved = np.zeros(K, np.int8)
frames = SurfaceFrames(normal, tangent1, tangent2, spacing, curved)


def total_push(x, y):
    """sum_k Gamma(y) chi(x - x_k) over the wall particles (equal masses: factor 1/2 left out)."""
    return sum(
        boundary_strength(np.array([x - wall_x[k], y]), k, frames, H, BETA)
        for k in range(K)
    )


fig, (ax_y, ax_x) = plt.subplots(1, 2, figsize=(10, 3.2), layout="constrained")
y = np.linspace(0.02, 3.2, 400)
ax_y.plot(y / H, [total_push(0.0, yi) * H / BETA for yi in y], label="above a wall particle")
ax_y.plot(y / H, [total_push(0.5 * DX, yi) * H / BETA for yi in y], "--",
          label="half-way between two")
ax_y.set(xlabel="distance from the wall y / h", ylabel="Σ_k Γ χ · h / β",
         title="normal push against distance", yscale="log", ylim=(1e-3, 50))
ax_y.axvline(2.0, color="k", lw=0.6)
ax_y.legend(fontsize=7)

x = np.linspace(-2.0, 2.0, 401) * DX
for yi in (0.5 * H, 1.0 * H, 1.5 * H):
    ax_x.plot(x / DX, [total_push(xi, yi) * H / BETA for xi in x], label=f"y = {yi / H:.1f} h")
for k in range(K):  # each wall particle's share at y = h: the hat chi of its spacing
    share = [boundary_strength(np.array([xi - wall_x[k], H]), k, frames, H, BETA) * H / BETA
             for xi in x]
    ax_x.plot(x / DX, share, ":", color="C1", lw=0.8)
ax_x.plot(wall_x / DX, np.zeros(K), "k^", ms=6, label="wall particles")
ax_x.set(xlabel="position along the wall x / dx", ylabel="Σ_k Γ χ · h / β",
         title="sliding along the wall: the same push everywhere", xlim=(-2, 2))
ax_x.legend(fontsize=7, ncols=2)
finish(fig, "step05_walls")
