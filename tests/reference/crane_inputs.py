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


def crane_arguments(crane: Crane) -> tuple:
    """Positional arguments (sections, E, rho, frame mass, S_b, point masses) of the
    reference functions ``beam_frequencies`` and ``beam_mode_shape``."""
    return (
        reference_sections(crane),
        crane.material.youngs_modulus,
        crane.material.density,
        crane.bottom_frame.mass,
        crane.bottom_frame.spring_stiffness,
        reference_point_masses(crane),
    )


def reference_frequencies(crane: Crane, count: int = 4, elements_per_metre: float = 4.0):
    """First ``count`` flexible frequencies (Hz) of the continuum reference of ``crane``."""
    from reference.beam_fe import beam_frequencies

    return beam_frequencies(
        *crane_arguments(crane), count=count, elements_per_metre=elements_per_metre
    )
