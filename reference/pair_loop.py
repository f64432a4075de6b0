"""`pair_loop`: how the reference compiles its neighbour loops.

Numba counts references to every array a function holds, and each array handed to an
inlined pair helper (`pair_vector`, `neighbour_cells`, `boundary_strength`, ...) is counted
up and down again around the call, an atomic operation each time, wherever its pruning pass
cannot prove the pair redundant (across the branches of the pair loop it mostly cannot).
In the one-pass force walk that was 19% of the time (benchmarks/NOTES.md, session 10). The
loops compiled with `pair_loop` allocate nothing: their scratch arrays come from the caller,
so they need no reference counting and are compiled without it (Numba's `_nrt` option).
The results are the same to the bit.
"""

from numba import njit

pair_loop = njit(cache=True, _nrt=False)
