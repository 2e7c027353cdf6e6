"""Synthetic scanning: scenes, ray casting, noise, scan plans and dataset generation."""
