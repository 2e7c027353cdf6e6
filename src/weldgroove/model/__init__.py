"""weldgroove.model."""
