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
def axis_separation(x, a, b, k, periodic, box_length):
    """x[a, k] - x[b, k], the minimum image on a periodic axis."""
    d = x[a, k] - x[b, k]
    if periodic[k]:
        d = minimum_image(d, box_length[k])
    return d


@njit(cache=True, inline="always")
def pair_vector(x, a, b, periodic, box_length, out):
    """r_ab = x[a] - x[b] with the minimum image on periodic axes; writes `out`, returns r^2.

    Written axis by axis (d is 2 or 3) rather than as a loop over range(d): every candidate
    pair passes through here, and the loop over a trip count known only at run time cost a
    tenth of the force walk (docs/decisions.md, *The pair vector axis by axis*). The same
    sums in the same order, so the same bits."""
    d = axis_separation(x, a, b, 0, periodic, box_length)
    out[0] = d
    r2 = d * d
    d = axis_separation(x, a, b, 1, periodic, box_length)
    out[1] = d
    r2 += d * d
    if x.shape[1] == 3:
        d = axis_separation(x, a, b, 2, periodic, box_length)
        out[2] = d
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
