"""weldgroove.io."""
