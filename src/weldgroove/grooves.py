"""Groove types: their named, ordered feature points and the surface segments between them.

Conventions (DESIGN.md): points are ordered from the brace (or left plate) towards the leg (or
right plate); a corner on a rounded transition is the intersection of the two neighbouring surfaces
extended, never a point on the rounding.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GrooveType:
    """A groove type: names of its feature points and of its surface segments, in profile order.

    Attributes
    ----------
    name : str
        Short identifier used in files, model cards and on the CLI (``"tjoint"``, ``"vgroove"``).
    point_names : tuple of str
        The K feature points, ``P1`` … ``PK``, in profile order.
    point_descriptions : tuple of str
        One line per point saying how it is defined.
    segment_names : tuple of str
        The surface segments of the groove template in profile order. Corner correction and the
        baselines fit one model per segment.
    inner : tuple of int
        Indices (0-based) of the inner corners that the paper reports first (P2, P4).
    """

    name: str
    point_names: tuple[str, ...]
    point_descriptions: tuple[str, ...]
    segment_names: tuple[str, ...]
    inner: tuple[int, ...] = (1, 3)

    @property
    def num_points(self) -> int:
        return len(self.point_names)


TJOINT = GrooveType(
    name="tjoint",
    point_names=("P1", "P2", "P3", "P4", "P5"),
    point_descriptions=(
        "brace edge: bevel face ∩ brace outer wall",
        "brace root toe: bevel face ∩ root bead (inner corner)",
        "root centre: on the bead surface, half way (arc length) from P2 to P4",
        "leg root toe: root bead ∩ leg surface (inner corner)",
        "leg edge: brace outer wall line (through P1) ∩ leg surface",
    ),
    segment_names=("brace_wall", "bevel", "bead", "leg"),
)

VGROOVE = GrooveType(
    name="vgroove",
    point_names=("P1", "P2", "P3", "P4", "P5"),
    point_descriptions=(
        "left plate edge: left surface ∩ left bevel",
        "left root toe: left bevel ∩ root bead (open root: the groove bottom)",
        "root centre: bead surface half way P2→P4 (open root: the groove bottom)",
        "right root toe: root bead ∩ right bevel (open root: the groove bottom)",
        "right plate edge: right bevel ∩ right surface",
    ),
    segment_names=("left_surface", "left_bevel", "bead", "right_bevel", "right_surface"),
)

GROOVES: dict[str, GrooveType] = {g.name: g for g in (TJOINT, VGROOVE)}


def get_groove(name: str) -> GrooveType:
    """Return the groove type called ``name``; a clear error names the known ones."""
    try:
        return GROOVES[name]
    except KeyError:
        known = ", ".join(sorted(GROOVES))
        raise ValueError(f"unknown groove type {name!r}; known types: {known}") from None
