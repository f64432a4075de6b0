"""twinsph.reference: the serial Numba oracle, float64, one function per stage."""
