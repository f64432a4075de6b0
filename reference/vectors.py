"""The two vector operations of every neighbour pair, written axis by axis (d is 2 or 3).

A loop over range(d), whose trip count Numba knows only at run time, cost the force walk
about a fifth of its time against these written-out forms (docs/decisions.md, *The pair
vector axis by axis*).
Each adds its terms in the order the loop did, so the results are the same to the bit.
"""

from numba import njit


@njit(cache=True, inline="always")
def difference_dot(u, a, b, r):
    """(u[a] - u[b]) . r, e.g. v_ab . r_ab."""
    total = (u[a, 0] - u[b, 0]) * r[0] + (u[a, 1] - u[b, 1]) * r[1]
    if r.shape[0] == 3:
        total += (u[a, 2] - u[b, 2]) * r[2]
    return total


@njit(cache=True, inline="always")
def difference_dot_of(u_a, a, u_b, b, r):
    """(u_a[a] - u_b[b]) . r, e.g. v_ab . r_ab with b's velocity from another array (the
    no-slip velocity of a wall particle, reference/density.py `wall_pressure`)."""
    total = (u_a[a, 0] - u_b[b, 0]) * r[0] + (u_a[a, 1] - u_b[b, 1]) * r[1]
    if r.shape[0] == 3:
        total += (u_a[a, 2] - u_b[b, 2]) * r[2]
    return total


@njit(cache=True, inline="always")
def add_scaled(out, a, scale, r):
    """out[a] += scale * r."""
    out[a, 0] += scale * r[0]
    out[a, 1] += scale * r[1]
    if r.shape[0] == 3:
        out[a, 2] += scale * r[2]
