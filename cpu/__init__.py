"""twinsph.cpu: the multi-core CPU backend ('parallel'), the reference's own per-particle
functions run on every core, with results equal to the reference's to the bit."""
