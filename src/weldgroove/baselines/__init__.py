"""weldgroove.baselines."""
