"""The batched cascade drive loop on random cranes (Hypothesis).

For a random admissible crane (other heights than 45 m, other sections,
masses and stiffnesses) hoisting from the bottom of its load range while
travelling under its default cascade loop: the batch against the
closed-loop engine while hoisting (``closed_loop_leg``, the fork error read
every 0.01 s): the fork error of the decay within 5 % of the largest
deflection at the carriage (the two plants truncate the same three modes in
different bases), no reference sample after the proven fork-ready time
outside the band widened by that difference, the reference's time at most
one sample plus that difference over the fork error's slope later, and where
it is earlier by more, the batch's exceedances in between within that
difference of the band (a grazing exit); the peak drive force within 1 % of
the reference's.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from stackercrane import motion
from stackercrane.studies.warehouse import engine
from stackercrane.studies.warehouse.loop_engine import CascadeBatch
from stackercrane.studies.warehouse.strategies import default_cascade

from .strategies import rack_cranes

TOL = 0.003


@st.composite
def crane_and_move(draw):
    crane = draw(rack_cranes(min_f1=0.3, max_f3=30.0))
    lo, hi = crane.lifting_carriage.position_range
    h1 = draw(st.floats(lo + 2.0, min(hi, lo + 12.0)))
    distance = draw(st.floats(2.0, 20.0))
    return crane, lo, h1, distance


@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),  # a reference run takes seconds
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(crane_and_move())
def test_random_crane_cascade_against_the_closed_loop_engine(case):
    crane, lo, h1, distance = case
    travel = motion.point_to_point(distance, v_max=3.0, a_max=1.0, j_max=2.0)
    hoist = motion.point_to_point(h1 - lo, v_max=1.0, a_max=1.0, j_max=2.0, start=lo)
    loop = default_cascade(crane)
    batch = CascadeBatch(crane, engine.mechanics(crane, 3), loop)
    assume(batch.applies(hoist))
    got, smp = batch.run(hoist, [travel], TOL, keep=True)
    assume(float(got.fork_ready[0] - got.motion_end[0]) <= 60.0)  # a bounded reference
    seen = {}
    run_ref = engine.closed_loop_move

    def spy(*args, **kw):
        seen["res"] = run_ref(*args, **kw)
        return seen["res"]

    engine.closed_loop_move = spy
    try:
        ref = engine.closed_loop_leg(crane, travel, hoist, loop, TOL, 3)
    finally:
        engine.closed_loop_move = run_ref
    res = seen["res"]
    t_end, ready = float(got.motion_end[0]), float(got.fork_ready[0])
    assert t_end == ref["motion_end"]
    dec = smp["decay"]
    lam, coef = dec["exponents"], dec["coefficients"][0]
    t = res.time
    e_ref = res.position - distance + res.carriage_inclination
    after = t >= t_end
    e_got = (np.exp(np.outer(t[after] - t_end, lam)) @ coef).real
    de = float(np.max(np.abs(e_got - e_ref[after])))
    deflection = smp["fork_error"][0] - (smp["position"][0] - distance)
    assert de <= 0.05 * float(np.max(np.abs(deflection)))
    assert np.all(np.abs(e_ref[t > ready]) <= TOL + de)
    allow = engine.CLOSED_LOOP_DT + engine.RESOLUTION
    if ready > t_end:
        slope = abs(complex(np.sum(coef * lam * np.exp(lam * (ready - t_end)))).real)
        allow += de / max(slope, 1e-300)
    assert ref["fork_ready"] <= ready + allow
    if ref["fork_ready"] < ready - allow:
        # a grazing exit: the batch's exceedances after the reference's time are
        # within the two plants' difference of the band
        late = t[after] > ref["fork_ready"]
        assert np.all(np.abs(e_got[late]) <= TOL + de)
    assert abs(float(got.peak_force[0]) - ref["peak_force"]) <= 1e-2 * ref["peak_force"]
