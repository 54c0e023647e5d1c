"""Inputs of the reference models taken from a crane description."""

from __future__ import annotations

from stackercrane import Crane


def reference_sections(crane: Crane) -> list[tuple[float, float, float]]:
    """(length, area, second_moment) per section, for the reference models."""
    return [(s.length, s.area, s.second_moment) for s in crane.sections]


def reference_point_masses(crane: Crane) -> list[tuple[float, float]]:
    """(height, mass) of the hoist unit, carriage + payload and top guide frame."""
    lc = crane.lifting_carriage
    return [
        (crane.hoist_unit.height, crane.hoist_unit.mass),
        (lc.position, lc.total_mass),
        (crane.height, crane.top_guide_frame.mass),
    ]
