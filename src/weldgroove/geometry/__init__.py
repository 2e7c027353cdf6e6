"""Joints and grooves as pure math: tubular T/Y joint and V-groove butt joint sections.

Geometry knows nothing of sensors: every function maps joint parameters (mm, degrees) to curves,
section polylines and feature points.
"""

from .tjoint import (
    MIN_FOLD_MARGIN,
    GroovePrep,
    SectionFrame,
    TJointSections,
    TJointSpec,
    brace_normal,
    dihedral_angle,
    groove_angle_for,
    leg_normal,
    max_wall_angle,
    saddle_fold_margin,
    saddle_point,
    saddle_tangent,
    section_frame,
    section_index,
    tjoint_sections,
)
from .vgroove import VGrooveSection, VGrooveSpec, vgroove_section

__all__ = [
    "MIN_FOLD_MARGIN",
    "GroovePrep",
    "SectionFrame",
    "TJointSections",
    "TJointSpec",
    "VGrooveSection",
    "VGrooveSpec",
    "brace_normal",
    "dihedral_angle",
    "groove_angle_for",
    "leg_normal",
    "max_wall_angle",
    "saddle_fold_margin",
    "saddle_point",
    "saddle_tangent",
    "section_frame",
    "section_index",
    "tjoint_sections",
    "vgroove_section",
]
