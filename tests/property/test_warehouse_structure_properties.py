"""The batched engine's structural outputs on random cranes (Hypothesis).

For a random admissible crane (other heights than 45 m, other sections and
masses) and a move between the I/O point and a random compartment under a
random strategy: the bending moment and shear at the foot and at mid-height
and the front wheel load at the engine's samples against the reference
simulation of travel while hoisting with its internal forces and wheel loads
(within 1 % of their peaks, as the fork error and the drive force of the
warehouse properties), the peak foot moment up to the fork-ready time, and
the static wheel loads summing to the weight.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stackercrane import motion
from stackercrane.structure.wheel_loads import WheelLoads
from stackercrane.studies.warehouse import engine
from stackercrane.studies.warehouse.strategies import Planner

from .strategies import one_compartment_rack, rack_cranes


@st.composite
def crane_and_move(draw):
    crane = draw(rack_cranes())
    lo, hi = crane.lifting_carriage.position_range
    h1 = draw(st.floats(lo + 0.3 * (hi - lo), hi))
    distance = draw(st.floats(2.0, 30.0))
    strategy = draw(st.sampled_from(["unshaped", "zv", "robust"]))
    wheelbase = draw(st.floats(3.0, 12.0))
    offset = draw(st.floats(-0.4, 0.4)) * wheelbase
    return crane, h1, distance, strategy, WheelLoads(wheelbase=wheelbase, mast_offset=offset)


@settings(
    max_examples=2,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(crane_and_move())
def test_random_crane_loads_against_the_reference(case):
    crane, h1, distance, strategy, wheels = case
    lo = crane.lifting_carriage.position_range[0]
    rack = one_compartment_rack(crane, distance, h1)
    plan = Planner(crane, rack)
    hoist = motion.point_to_point(h1 - lo, v_max=1.0, a_max=1.0, j_max=2.0, start=lo)
    z = 0.5 * crane.height
    mech = engine.mechanics(crane, 3, (z,), wheels)
    travel = plan.travels(strategy, np.array([distance]), hoist)
    probe = engine.propagate(mech, hoist, travel, 1.0)
    tol = max(0.3 * float(probe.peak_fork_error[0]), 1e-6)  # a short decay, a quick test
    batch, smp = engine.propagate(mech, hoist, travel, tol, keep=True)
    dt = float(smp["time"][1] - smp["time"][0])
    prof = plan.profile(strategy, distance, hoist)
    ref = engine.reference_move(
        crane,
        prof,
        hoist,
        modes=3,
        rtol=1e-10,
        dt=dt,
        after=float(batch.waiting[0]) + 0.5,
        internal_forces=[0.0, z],
        wheel_loads=wheels,
    )
    st_ = ref.structure
    n = smp["time"].size
    loads = smp["loads"][0]
    front0 = st_.static_wheel_loads[0]
    cols = (
        st_.names[0],  # the moment at the foot
        st_.names[1],  # at mid-height
        st_.names[2],  # the shear at the foot
        st_.names[3],
        "wheel_load_front",
    )
    for i, name in enumerate(cols):
        y = st_.column(name)[:n]
        base = front0 if name == "wheel_load_front" else 0.0
        peak = np.max(np.abs(y - base))
        assert np.max(np.abs(loads[i] + base - y)) <= 1e-2 * peak, name
    # the peak over the move and its decay up to the fork-ready time
    ready = st_.time <= batch.fork_ready[0] + 1e-9
    ref_peak = np.max(np.abs(st_.column(cols[0])[ready]))
    assert abs(batch.peak_moment[0, 0] - ref_peak) <= 1e-2 * ref_peak
    f0, r0 = mech.loads.static(mech.mc)
    weight = crane.total_mass * crane.model_options.gravity_acceleration
    assert abs(f0 + r0 - weight) <= 1e-12 * weight
    assert abs(f0 - front0) <= 1e-12 * weight
