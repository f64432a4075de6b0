"""Step 1: the two kernels W(q), their slopes dW/dr, and their normalisation on a lattice.

python docs/figures/step01_kernels.py   (writes step01_kernels.png)
"""

import matplotlib.pyplot as plt
import numpy as np
from figure_common import finish

from twinsph.reference.kernels import CUBIC, WENDLAND, kernel_dwdr, kernel_norm, kernel_w

KERNELS = {"Wendland C2": WENDLAND, "cubic spline": CUBIC}
h = 1.0
q = np.linspace(0.0, 2.2, 221)

fig, (ax_w, ax_dw, ax_sum) = plt.subplots(1, 3, figsize=(10, 3.0))
for label, kid in KERNELS.items():
    alpha_d = kernel_norm(kid, 2, h)
    ax_w.plot(q, [kernel_w(kid, qi, alpha_d) for qi in q], label=label)
    ax_dw.plot(q, [kernel_dwdr(kid, qi, alpha_d, h) for qi in q], label=label)
ax_w.set(xlabel="q = r/h", ylabel="W h² (2D)", title="W(q), zero from q = 2")
ax_dw.set(xlabel="q = r/h", ylabel="dW/dr h³ (2D)", title="dW/dr, the pair force's shape")
ax_w.legend()

# The normalisation: integral W dA = 1 holds for the kernel; on a square lattice of spacing
# dx the particle sum sum_b dx^2 W_ab approaches 1 as h/dx grows.
ratios = np.linspace(0.8, 2.5, 60)
offsets = np.arange(-6, 7)
gx, gy = np.meshgrid(offsets, offsets)
r_lattice = np.hypot(gx, gy).ravel()
for label, kid in KERNELS.items():
    sums = []
    for ratio in ratios:  # dx = 1, h = ratio
        alpha_d = kernel_norm(kid, 2, ratio)
        sums.append(sum(kernel_w(kid, r / ratio, alpha_d) for r in r_lattice))
    ax_sum.plot(ratios, sums, label=label)
for ratio, colour in ((1.5, "C0"), (1.3, "C1")):
    ax_sum.axvline(ratio, color=colour, ls=":", lw=1)
ax_sum.axhline(1.0, color="k", lw=0.6)
ax_sum.set(xlabel="h / dx", ylabel="Σ_b dx² W_ab", title="lattice sum (defaults dotted)",
           ylim=(0.9, 1.1))
fig.tight_layout()
finish(fig, "step01_kernels")
