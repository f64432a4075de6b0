"""twinsph benchmarks: speed, scaling and validation scripts (run as python -m benchmarks.X)."""
