"""twinsph.cases: the shipped scenes."""
