"""Free and periodic space: the one place where wrap-around lives (after JAX MD's `space`).

`pair_vector` is the only way any stage measures r_ab = r_a - r_b: on a periodic axis it
takes the minimum image. `wrap_into_box` puts positions that crossed a periodic face back
into [lo, hi). Nothing else in the reference knows about periodicity except the cell
grid's neighbour-cell wrap in `table.neighbour_cells`.
"""

import math

from numba import njit


@njit(cache=True, inline="always")
def minimum_image(d, length):
    """The image of separation d nearest to zero on an axis of period `length`."""
    return d - length * math.floor(d / length + 0.5)


@njit(cache=True, inline="always")
def pair_vector(x, a, b, periodic, box_length, out):
    """r_ab = x[a] - x[b] with the minimum image on periodic axes; writes `out`, returns r^2."""
    r2 = 0.0
    for k in range(x.shape[1]):
        d = x[a, k] - x[b, k]
        if periodic[k]:
            d = minimum_image(d, box_length[k])
        out[k] = d
        r2 += d * d
    return r2


@njit(cache=True)
def wrap_into_box(x, periodic, lo, box_length):
    """Move positions on periodic axes back into [lo, lo + length)."""
    for i in range(x.shape[0]):
        for k in range(x.shape[1]):
            if periodic[k]:
                wrapped = lo[k] + (x[i, k] - lo[k]) % box_length[k]
                # rounding can put it on hi itself, which is lo on this axis
                x[i, k] = wrapped if wrapped < lo[k] + box_length[k] else lo[k]
