"""The batched cascade drive loop (studies.warehouse.loop_engine) against the closed-loop
engine while hoisting (engine.closed_loop_leg), the feedforward's closed form against
control.feedforward, the fork-ready proof against dense samples of the decay and against
the matrix exponential, and step halving for the error of the steps."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from stackercrane import Crane, motion
from stackercrane.studies.warehouse import Rack, engine, loop_engine, rack_cycles
from stackercrane.studies.warehouse.loop_engine import CascadeBatch, _Feedforward
from stackercrane.studies.warehouse.strategies import default_cascade

TOL = 0.003  # fork tolerance, m
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _coarse_paper(payload: float | None = None) -> Crane:
    c = Crane().with_elements((1, 2, 4))
    if payload is not None:
        c = replace(c, lifting_carriage=replace(c.lifting_carriage, payload=payload))
    return c


def _crane_30m() -> Crane:
    return Crane.from_toml(EXAMPLES / "crane_30m.toml").with_elements((2, 3))


def _stiffer(crane: Crane, factor: float = 1.03) -> Crane:
    E = crane.material.youngs_modulus
    return replace(crane, material=replace(crane.material, youngs_modulus=factor * E))


def _move(distance: float, h0: float, h1: float):
    travel = motion.point_to_point(distance, v_max=3.0, a_max=1.0, j_max=2.0)
    hoist = motion.point_to_point(h1 - h0, v_max=1.0, a_max=1.0, j_max=2.0, start=h0)
    return travel, hoist


def _run(crane: Crane, hoist, travels, *, keep: bool = False, loop: object = None, **kw):
    loop = default_cascade(crane) if loop is None else loop
    batch = CascadeBatch(crane, engine.mechanics(crane, 3), loop)
    return batch.run(hoist, travels, TOL, keep=keep, **kw)


def test_feedforward_in_closed_form_equals_the_feedforward_of_the_full_model():
    """F_ff = m a - Σ κ Im S (held modes below the cutoff) against feedforward() of the
    full 48-element model at three load positions: the neglected held modes above the
    reference's Nyquist frequency (about 1 N transients each after a jerk step) bound the
    difference; measured 7.5e-6 of the peak, asserted 1e-4."""
    crane = Crane.from_toml(EXAMPLES / "paper_crane.toml")
    p = motion.point_to_point(30.0, v_max=3.0, a_max=1.0, j_max=2.0)
    t = np.arange(0.0, p.duration + 5.0, 0.01)
    tr = engine.Travel.from_profile(p)
    acc = tr.evaluate(t)[2][:, None]
    for h in (1.0, 20.0, 44.0):
        ref = engine.reference_feedforward(crane.model(load_position=h).modes(), p, t).force
        ff = _Feedforward([loop_engine.held_feedforward(crane, h)], [tr], True)
        got = ff.force(t, np.full(t.size, h), acc)[:, 0]
        assert np.max(np.abs(got - ref)) <= 1e-4 * np.max(np.abs(ref))


CASES = {
    "paper laden, hoist up": (_coarse_paper(), 12.0, 1.0, 9.0),
    "paper empty, hoist down": (_coarse_paper(0.0), 20.0, 9.0, 1.0),
    "30 m crane, hoist up": (_crane_30m(), 25.0, 1.0, 8.0),
    "paper laden, plant 3 % stiffer": (_stiffer(_coarse_paper()), 12.0, 1.0, 9.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_legs_against_the_closed_loop_engine(case, monkeypatch):
    """Fork error, fork-ready time, motion end, forces and works against closed_loop_leg.

    The reference reads the fork error on samples every 0.01 s and returns one sample
    after the last one outside the band; the batch's time is proven to 1e-5 s on its
    closed form.  The two plants are the same three modes of the mast without the
    carriage truncated in different bases (free modes with the rigid travel mode there,
    held modes with the frame here): the fork error of the decay differs by Δe, measured
    0.04 to 0.55 % of the largest deflection at the carriage during the move (asserted
    1 %); no reference sample after the proven time leaves the band widened by Δe, the
    reference's time is later by at most one sample plus Δe over the fork error's slope
    at the exit, and where it is earlier by more (a grazing exit) the batch's
    exceedances in between are within Δe of the band.  The step error of the batch
    is estimated by halving its steps (4/3 of the change, second order); the reference's
    own quadrature of forces and powers (trapezoid at 0.01 s) is good to
    (0.01 s)² |λ|²/12 of the quantity's scale, |λ| the fastest closed-loop eigenvalue.
    On the stiffer plant both run on the plant (its own feedforward), and its fork-ready
    time differs from the nominal one by far more than these tolerances."""
    crane, d, h0, h1 = CASES[case]
    travel, hoist = _move(d, h0, h1)
    seen = {}
    run_ref = engine.closed_loop_move

    def spy(*args, **kw):
        seen["res"] = run_ref(*args, **kw)
        return seen["res"]

    monkeypatch.setattr(engine, "closed_loop_move", spy)
    ref = engine.closed_loop_leg(crane, travel, hoist, default_cascade(crane), TOL, 3)
    res = seen["res"]
    got, smp = _run(crane, hoist, [travel], keep=True)
    monkeypatch.setattr(engine, "SAMPLES_PER_PERIOD", 2 * engine.SAMPLES_PER_PERIOD)
    fine = _run(crane, hoist, [travel])
    monkeypatch.undo()
    dec = smp["decay"]
    lam, coef = dec["exponents"], dec["coefficients"][0]
    quad = (0.01**2) * float(np.max(np.abs(lam))) ** 2 / 12.0

    def step_error(key: str) -> float:
        return 4.0 / 3.0 * abs(float(getattr(got, key)[0]) - float(getattr(fine, key)[0]))

    assert got.motion_end[0] == pytest.approx(ref["motion_end"], abs=1e-12)
    t_end, ready = float(got.motion_end[0]), float(got.fork_ready[0])
    # the fork error of the decay against the reference's samples
    t = res.time
    e_ref = res.position - d + res.carriage_inclination
    after = t >= t_end
    e_got = (np.exp(np.outer(t[after] - t_end, lam)) @ coef).real
    de = float(np.max(np.abs(e_got - e_ref[after])))
    deflection = smp["fork_error"][0] - (smp["position"][0] - d)  # φ(h)ᵀη at the carriage
    assert de <= 0.01 * float(np.max(np.abs(deflection)))
    assert np.all(np.abs(e_ref[t > ready]) <= TOL + de)
    slope = abs(complex(np.sum(coef * lam * np.exp(lam * (ready - t_end)))).real)
    allow = engine.CLOSED_LOOP_DT + 3.0 * step_error("fork_ready") + engine.RESOLUTION
    if ready > t_end:
        allow += de / max(slope, 1e-300)
    assert ref["fork_ready"] <= ready + allow
    if ref["fork_ready"] < ready - allow:
        # a grazing exit: the batch's exceedances after the reference's time are
        # within the two plants' difference of the band
        assert np.all(np.abs(e_got[t[after] > ref["fork_ready"]]) <= TOL + de)
    peak = ref["peak_force"]
    for key in ("peak_force", "rms_force"):
        bound = quad * peak + 3.0 * step_error(key)
        assert abs(float(getattr(got, key)[0]) - ref[key]) <= bound, key
    gross = ref["travel_positive"] - ref["travel_negative"]
    for key in ("travel_positive", "travel_negative"):
        bound = quad * gross + 3.0 * step_error(key)
        assert abs(float(getattr(got, key)[0]) - ref[key]) <= bound, key
    power = ref["peak_power"]
    assert abs(float(got.peak_power[0]) - power) <= quad * power + 3.0 * step_error("peak_power")
    hoist_scale = ref["hoist_positive"] - ref["hoist_negative"]
    for key in ("hoist_positive", "hoist_negative"):
        bound = quad * hoist_scale + 3.0 * step_error(key)
        assert abs(float(getattr(got, key)[0]) - ref[key]) <= bound, key
    # dissipative: the drive and the hoist together put in at least the potential energy
    mc = crane.lifting_carriage.total_mass
    g = crane.model_options.gravity_acceleration
    net = got.travel_positive[0] + got.travel_negative[0] + got.hoist_positive[0]
    net += got.hoist_negative[0]
    assert net - mc * g * (h1 - h0) >= -quad * (gross + hoist_scale)
    if "stiffer" in case:
        nominal = _run(_coarse_paper(), hoist, [travel])
        assert abs(float(nominal.fork_ready[0]) - ready) > 10.0 * allow


def test_fork_ready_proof_against_dense_samples_and_the_matrix_exponential():
    """The decay from the motion end: its exponential sum equals expm(M t) w0 on the fork
    row (to the rounding of the decomposition and of expm), no dense sample (1 ms) after
    the proven time leaves the band, and one within a sample step before it leaves the
    band narrowed by the amplitude the proof bounds without searching (1e-3 of it)."""
    crane = _coarse_paper()
    hoist = motion.point_to_point(8.0, v_max=1.0, a_max=1.0, j_max=2.0, start=1.0)
    travels = [motion.point_to_point(d, v_max=3.0, a_max=1.0, j_max=2.0) for d in (3.0, 12.0, 30.0)]
    got, smp = _run(crane, hoist, travels, keep=True)
    dec = smp["decay"]
    M, w0, row = dec["matrix"], dec["state"], dec["fork_row"]
    lam, coef = dec["exponents"], dec["coefficients"]
    wait = got.fork_ready - got.motion_end
    assert np.all(wait > 0.0)
    for i in range(len(travels)):
        t = np.arange(0.0, wait[i] + 5.0, 1e-3)
        e = (np.exp(np.outer(t, lam)) @ coef[i]).real
        for tt in (0.0, 0.37, wait[i]):
            ref = row @ (expm(M * tt) @ w0[i])
            amp = float(np.sum(np.abs(coef[i])))
            assert abs((np.exp(lam * tt) @ coef[i]).real - ref) <= 1e-9 * amp
        after = t > wait[i]
        assert np.all(np.abs(e[after]) <= TOL)
        # the proof bounds terms summing to at most 1e-3 of the tolerance by their
        # amplitude: the sum reaches the band so narrowed within a sample of the time
        last = t[np.flatnonzero(np.abs(e) > (1.0 - 1e-3) * TOL)[-1]]
        assert wait[i] - last <= 1e-3 + engine.RESOLUTION


def test_zero_travel_holds_the_frame_and_lifts():
    """No travel (the loop holds the frame while the load is lifted): nothing excites the
    mast in the linear model, the fork is ready at the hoist's end, no drive force, and
    the hoist's work is the lift m_c g Δh plus m_c ∫ḧḣ = 0 (to the trapezoid's error on
    the grid: T δ²/12 max|p''| with p = m_c (g + ḧ) ḣ)."""
    crane = _coarse_paper()
    _, hoist = _move(1.0, 1.0, 9.0)
    got, smp = _run(
        crane, hoist, [None, motion.point_to_point(1e-3, v_max=3.0, a_max=1.0)], keep=True
    )
    assert got.fork_ready[0] == got.motion_end[0] == pytest.approx(hoist.duration, abs=1e-12)
    assert got.peak_force[0] == 0.0 and got.travel_positive[0] == 0.0
    mc = crane.lifting_carriage.total_mass
    g = crane.model_options.gravity_acceleration
    t = np.linspace(0.0, hoist.duration, 20001)
    p = mc * (g + hoist.acceleration(t)) * hoist.velocity(t)
    p2 = np.max(np.abs(np.gradient(np.gradient(p, t), t)))
    d = float(np.max(np.diff(smp["time"])))
    assert abs(got.hoist_positive[0] + got.hoist_negative[0] - mc * g * 8.0) <= (
        hoist.duration * d * d / 12.0 * p2 + 1e-9 * mc * g * 8.0
    )
    # a 1 mm travel differs little: its peak force is that of 1 mm of the loop's motion
    assert got.fork_ready[1] >= got.motion_end[1]


def test_rack_cycles_cascade_reads_the_batch():
    """The cascade strategy of rack_cycles is the batch's legs (same numbers)."""
    crane = _coarse_paper()
    rack = Rack(np.array([6.0, 14.0]), np.array([9.0]), io_points=[[0.0, 1.0]])
    res = rack_cycles(crane, rack, ("cascade",), cycles=("single",), rigid=False)
    lc = crane.lifting_carriage
    empty = replace(crane, lifting_carriage=replace(lc, payload=0.0))
    hoist = motion.point_to_point(8.0, v_max=1.0, a_max=1.0, j_max=2.0, start=1.0)
    hoist_back = motion.point_to_point(-8.0, v_max=1.0, a_max=1.0, j_max=2.0, start=9.0)
    travels = [motion.point_to_point(d, v_max=3.0, a_max=1.0, j_max=2.0) for d in (6.0, 14.0)]
    loop = default_cascade(crane)  # the laden crane's loop drives both (rack_cycles)
    out = _run(crane, hoist, travels, loop=loop)
    back = _run(empty, hoist_back, travels, loop=loop)
    storage = out.fork_ready + back.fork_ready + rack.pick_time + rack.drop_time
    out_e = _run(empty, hoist, travels, loop=loop)
    back_l = _run(crane, hoist_back, travels, loop=loop)
    retrieval = out_e.fork_ready + back_l.fork_ready + rack.pick_time + rack.drop_time
    want = 0.5 * (storage + retrieval)
    assert np.max(np.abs(res.single["cascade"]["time"][0] - want)) <= 1e-9 * np.max(want)


def test_plant_stiffer_than_the_drive_model_against_a_dense_integration(monkeypatch):
    """The feedforward from the model (``design``), the plant 3 % stiffer: the state at
    the motion end and the fork error on the grid against solve_ivp (DOP853, rtol 1e-9)
    of the same loop equations on the plant (the table's feedforward read on a 0.1 ms
    grid, interpolated), within three times the batch's step error (step halving) plus 1e-7 of
    the state's scale; the model's feedforward on the plant ends elsewhere than the
    plant's own (the test sees the mismatch)."""
    from scipy.integrate import solve_ivp

    from stackercrane.studies.warehouse.loop_engine import _loop

    model = _coarse_paper()
    plant = _stiffer(model)
    travel, hoist = _move(4.0, 1.0, 3.0)
    loop = default_cascade(model)
    mech = engine.mechanics(plant, 3)

    def run(design):
        return CascadeBatch(plant, mech, loop, design=design).run(hoist, [travel], TOL, keep=True)

    got, smp = run(model)
    own = run(None)[1]
    monkeypatch.setattr(engine, "SAMPLES_PER_PERIOD", 2 * engine.SAMPLES_PER_PERIOD)
    fine = run(model)[1]
    monkeypatch.undo()
    batch = CascadeBatch(plant, mech, loop, design=model)
    tr = engine.Travel.from_profile(travel)
    ff = _Feedforward(batch._table(hoist), [tr], True)
    tq = engine.CLOSED_LOOP_DT * np.arange(int(got.motion_end[0] / engine.CLOSED_LOOP_DT) + 3)
    acc_q = tr.evaluate(tq)[2][:, None]
    lift = engine._lift(hoist)

    t_end = float(got.motion_end[0])
    # the table's samples (exact), read as the loop table reads them at each evaluation
    nq = acc_q.shape[0]
    J = ff.hs.size
    jj, qq = np.repeat(np.arange(J), nq), np.tile(np.arange(nq), J)
    V = ff._samples(jj, qq, acc_q)[:, 0].reshape(J, nq)

    def feedforward(t: float, h: float) -> float:
        x = t / engine.CLOSED_LOOP_DT
        q = min(int(np.floor(x + 1e-9)), nq - 2)
        w = x - q
        i, s = (int(v[0]) if k == 0 else float(v[0]) for k, v in enumerate(ff.where(np.array([h]))))
        f = (1.0 - w) * V[i, q] + w * V[i, q + 1]
        if s:
            f += s * ((1.0 - w) * V[i + 1, q] + w * V[i + 1, q + 1] - f)
        return f

    def rhs(t, z):
        hv = lift.evaluate(np.array([t]))[:3]
        A, B = _loop(mech.coefficients(hv[0], hv[1], hv[2]), batch.gains)[:2]
        ev = tr.evaluate(np.array([t]))
        return A[0] @ z + B[0] @ np.array([ev[1, 0], ev[0, 0], feedforward(t, hv[0, 0])])

    m = smp["end_state"].shape[1]
    # piecewise between the samples (the read has kinks there)
    knots = np.unique(np.concatenate((tq[tq < t_end], [t_end])))
    z = np.zeros(m)
    pieces = []
    for a, b in itertools.pairwise(knots):
        sol = solve_ivp(rhs, (a, b), z, method="DOP853", rtol=1e-9, atol=1e-12, dense_output=True)
        z = sol.y[:, -1]
        pieces.append(sol)

    ends = np.array([p.y[:, -1] for p in pieces])  # the state at every knot
    z_ref = ends[-1]
    scale = np.max(np.abs(ends), axis=0)

    def dense(t: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(pieces) - 1)
        return np.array([pieces[int(kk)].sol(tt) for kk, tt in zip(k, t, strict=True)]).T

    err_step = 4.0 / 3.0 * np.abs(smp["end_state"][0] - fine["end_state"][0])
    assert np.all(np.abs(smp["end_state"][0] - z_ref) <= 3.0 * err_step + 1e-7 * scale)
    tg = smp["time"]
    inside = tg <= t_end
    K = engine.DEFAULT_MODES
    co = mech.coefficients(*lift.evaluate(tg[inside])[:3])
    zs = dense(tg[inside])
    fork_ref = np.einsum("nm,mn->n", co["fork_y"], zs[: 2 * K]) + zs[2 * K] - 4.0
    diff = np.abs(smp["fork_error"][0][inside] - fork_ref)
    fine_fork = np.interp(tg[inside], fine["time"], fine["fork_error"][0])
    bound = 3.0 * 4.0 / 3.0 * np.max(np.abs(smp["fork_error"][0][inside] - fine_fork))
    assert np.max(diff) <= bound + 1e-7 * np.max(np.abs(fork_ref))
    assert np.max(np.abs(own["end_state"][0] - smp["end_state"][0])) > 10.0 * (
        np.max(3.0 * err_step + 1e-7 * scale)
    )
