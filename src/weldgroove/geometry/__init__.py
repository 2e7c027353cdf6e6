"""weldgroove.geometry."""
