"""weldgroove.evaluate."""
