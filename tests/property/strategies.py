"""Hypothesis strategies for random valid cranes."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from stackercrane import (
    BottomFrame,
    Crane,
    HoistUnit,
    LiftingCarriage,
    MastSection,
    Material,
    TopGuideFrame,
)


@st.composite
def sections(draw, max_sections: int = 4, max_elements: int = 12):
    n = draw(st.integers(1, max_sections))
    return tuple(
        MastSection(
            length=draw(st.floats(0.5, 20.0)),
            area=draw(st.floats(0.002, 0.05)),
            second_moment=draw(st.floats(1e-4, 5e-3)),
            elements=draw(st.integers(1, max_elements)),
        )
        for _ in range(n)
    )


@st.composite
def cranes(draw, max_sections: int = 4, max_elements: int = 12, rotary: bool | None = False):
    """A random admissible crane (SI units); load anywhere in a random range."""
    secs = draw(sections(max_sections, max_elements))
    height = math.fsum(s.length for s in secs)  # as Crane.height computes it
    lo = draw(st.floats(0.0, 0.5 * height))
    hi = draw(st.floats(lo, height))
    pos = draw(st.floats(lo, hi))
    return Crane(
        sections=secs,
        material=Material(
            youngs_modulus=draw(st.floats(5e10, 3e11)), density=draw(st.floats(2000, 9000))
        ),
        bottom_frame=BottomFrame(
            mass=draw(st.floats(100.0, 1e4)), spring_stiffness=draw(st.floats(1e6, 1e11))
        ),
        hoist_unit=HoistUnit(mass=draw(st.floats(1.0, 2000.0)), height=draw(st.floats(0, height))),
        top_guide_frame=TopGuideFrame(mass=draw(st.floats(1.0, 500.0))),
        lifting_carriage=LiftingCarriage(
            mass=draw(st.floats(10.0, 2000.0)),
            payload=draw(st.floats(0.0, 5000.0)),
            position=pos,
            position_range=(lo, hi),
        ),
        rotary_inertia=draw(st.booleans()) if rotary is None else rotary,
    )


@st.composite
def rack_cranes(draw, min_f1: float = 0.2, max_f3: float = 40.0):
    """A small random crane for moves between compartments: a load range of 2 m or more,
    three held modes of the mast without the carriage, f1 >= ``min_f1`` and f3 <=
    ``max_f3`` (Hz: moves a few periods long, a bounded time grid)."""
    from hypothesis import assume

    crane = draw(cranes(max_sections=3, max_elements=4))
    lo, hi = crane.lifting_carriage.position_range
    assume(hi - lo >= 2.0)
    model = crane.model(load_position=0.5 * (lo + hi))
    assume(model.dof >= 5)
    md = model.modes(3, base="held")
    assume(float(md.frequencies_hz[0]) >= min_f1 and float(md.frequencies_hz[-1]) <= max_f3)
    return crane


def one_compartment_rack(crane, distance: float, level: float):
    """A rack of one compartment ``distance`` m along the aisle at load position ``level``
    (m), the I/O point at the aisle's start and the bottom of the load range, fitted to
    ``crane``; travel limits 3.0 m/s, 1.5 m/s², 3.0 m/s³, hoist 1.0 m/s, 1.0 m/s², 2.0 m/s³."""
    import numpy as np

    from stackercrane.studies.warehouse import Rack
    from stackercrane.studies.warehouse.rack import AxisLimits

    rack = Rack(
        np.array([distance]),
        np.array([level]),
        io_points=[[0.0, crane.lifting_carriage.position_range[0]]],
        travel=AxisLimits(3.0, 1.5, 3.0),
        hoist=AxisLimits(1.0, 1.0, 2.0),
    )
    rack.for_crane(crane)
    return rack
