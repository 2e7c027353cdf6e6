"""Baselines behind the common extractor interface (issue 5).

- :class:`RansacExtractor` — RANSAC groove parametrisation after Cibicik et al. (Sensors 2021),
  reconstructed in ``docs/reference/ransac_baseline.md``; ``conventional=True`` gives the plain
  sequential-RANSAC comparator of its §3.9.
- :class:`DerivativeExtractor` — the labeller's second-derivative corner detector run on raw
  profiles, the naive baseline.

Both return :class:`weldgroove.features.GrooveFeatures` from ``__call__(profile)`` and a list of
them from ``.batch(profiles)``; neither raises on bad profile data.
"""

from .derivative import DerivativeExtractor, DerivativeParams
from .ransac import RansacExtractor, RansacParams, RansacResult

__all__ = [
    "DerivativeExtractor",
    "DerivativeParams",
    "RansacExtractor",
    "RansacParams",
    "RansacResult",
]
