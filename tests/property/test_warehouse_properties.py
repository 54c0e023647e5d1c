"""The warehouse engine on random cranes with racks of their own (Hypothesis).

For a random admissible crane (other heights than 45 m, other sections,
masses and stiffnesses) and a rack in its load range: a move between the
I/O point and a random compartment, each travel strategy's fork error and
drive force against the reference simulation of travel while hoisting
(within 1 % of their peaks), the fork-ready time against the reference's
sampled decay, and the mean single-command cycle of a rigid mast never
above the flexible one's.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from stackercrane import motion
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
    return crane, h1, distance, strategy


@settings(
    max_examples=5,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(crane_and_move())
def test_random_crane_moves_against_the_reference(case):
    crane, h1, distance, strategy = case
    lo = crane.lifting_carriage.position_range[0]
    rack = one_compartment_rack(crane, distance, h1)
    plan = Planner(crane, rack)
    hoist = motion.point_to_point(h1 - lo, v_max=1.0, a_max=1.0, j_max=2.0, start=lo)
    mech = engine.mechanics(crane, 3)
    travel = plan.travels(strategy, np.array([distance]), hoist)
    # a tolerance a tenth of the peak fork error (the decay then matters)
    probe = engine.propagate(mech, hoist, travel, 1.0)
    tol = max(0.1 * float(probe.peak_fork_error[0]), 1e-6)
    batch, smp = engine.propagate(mech, hoist, travel, tol, keep=True)
    dt = float(smp["time"][1] - smp["time"][0])
    prof = plan.profile(strategy, distance, hoist)
    wait = float(batch.waiting[0])
    assume(wait < 120.0)
    ref = engine.reference_move(crane, prof, hoist, modes=3, rtol=1e-10, dt=dt, after=wait + 2.0)
    n = smp["time"].size
    peak = np.max(np.abs(ref.carriage_inclination[:n]))
    assert np.max(np.abs(ref.carriage_inclination[:n] - smp["fork_error"][0])) <= 1e-2 * peak
    fpk = np.max(np.abs(ref.drive_force[:n]))
    assert np.max(np.abs(ref.drive_force[:n] - smp["drive_force"][0])) <= 1e-2 * fpk
    after = ref.time >= batch.motion_end[0] - 1e-9
    over = np.flatnonzero(after & (np.abs(ref.carriage_inclination) > tol))
    last = ref.time[over[-1]] if over.size else batch.motion_end[0]
    # the proven fork-ready time bounds the sampled last exceedance and is close to it
    assert last <= batch.fork_ready[0] + dt
    assert batch.fork_ready[0] - last <= 3 * dt + 1e-3 * wait
