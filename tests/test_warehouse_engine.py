"""The batched warehouse engine: its exponential steps, travels, settling proof and shapers,
each against an independent computation; a plant whose stiffness differs from the model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import expm

from stackercrane import Crane, motion
from stackercrane.response.hoisting import scheduled_shaper
from stackercrane.response.moves import free_response_settling_time
from stackercrane.studies.warehouse import Rack, engine
from stackercrane.studies.warehouse.engine import Travel, settling_times
from stackercrane.studies.warehouse.strategies import STRATEGIES, Planner, UnitShapers

EPS = np.finfo(float).eps


@pytest.mark.parametrize("scale", [0.05, 0.4, 3.0, 40.0])
def test_phi_functions_against_the_block_exponential(scale):
    """e^X, φ₁, φ₂ from the top row of expm([[X, I, 0], [0, 0, I], [0, 0, 0]]) (Van Loan)."""
    rng = np.random.default_rng(7)
    m = 6
    X = rng.standard_normal((5, m, m))
    X *= scale / np.linalg.norm(X, 1, axis=(1, 2))[:, None, None]
    E, P1, P2 = engine._phi_functions(X)
    for i in range(X.shape[0]):
        Z = np.zeros((3 * m, 3 * m))
        Z[:m, :m] = X[i]
        Z[:m, m : 2 * m] = np.eye(m)
        Z[m : 2 * m, 2 * m :] = np.eye(m)
        F = expm(Z)
        for got, ref in ((E[i], F[:m, :m]), (P1[i], F[:m, m : 2 * m]), (P2[i], F[:m, 2 * m :])):
            # the squarings amplify rounding by about the growth of e^{X} over the scaling
            bound = 1e3 * EPS * max(1.0, scale) * np.exp(scale) * np.linalg.norm(ref, 1)
            assert np.linalg.norm(got - ref, 1) <= bound


def test_shaped_travel_equals_the_shaped_profile():
    """Travel.shaped against Profile.shaped: position, velocity, acceleration everywhere."""
    base = motion.point_to_point(38.0, v_max=3.0, a_max=1.0, j_max=2.0)
    shapers = [
        motion.shaper("zv", frequency_hz=0.44, damping_ratio=0.02),
        motion.shaper("ei", frequency_hz=0.9, damping_ratio=0.03),
        motion.robust_shaper(0.4, 0.6, damping_ratio=0.02),
    ]
    for shp in shapers:
        ref = base.shaped(shp)
        tr = Travel.from_profile(base).shaped(shp.times, shp.amplitudes)
        t = np.concatenate((np.linspace(-1.0, ref.end_time + 1.0, 4001), ref.breakpoints))
        inside = (t >= 0.0) & (t <= ref.end_time)
        tc = np.clip(t, 0.0, ref.end_time)
        got = tr.evaluate(t)
        for row, fn, peak in (
            (0, ref.position, 38.0),
            (1, ref.velocity, ref.peak_velocity),
            (2, ref.acceleration, ref.peak_acceleration),
        ):
            want = fn(tc) if row == 0 else np.where(inside, fn(tc), 0.0)
            assert np.max(np.abs(got[row] - want)) <= 1e-12 * peak
        assert tr.end_time == pytest.approx(ref.end_time, abs=1e-12)


def test_vectorised_settling_proof_against_the_scalar_one_and_dense_samples():
    """settling_times per row against free_response_settling_time (the same search, one row
    at a time) and against dense samples of the decay: never later than the scalar proof,
    no sample beyond it leaves the band, and the sum leaves the band within the resolution
    before it (the scalar proof bounds fewer terms by their amplitude alone when it sees one
    row, so it can stop up to a few ms later: measured 1.7 ms on one of these rows)."""
    rng = np.random.default_rng(3)
    omega = np.array([2.7, 15.1, 41.0])
    for c in (np.array([0.06, 0.45, 3.7]), np.array([0.05, 40.0, 100.0])):  # the last overdamped
        w = np.array([1.0, 0.3, 0.05])
        n = 60
        e = rng.standard_normal((n, 3)) * np.array([0.02, 0.004, 0.001])
        ed = rng.standard_normal((n, 3)) * np.array([0.05, 0.05, 0.05])
        e[:5] *= 1e-3  # rows that never leave the band
        ed[:5] *= 1e-3
        lam, coef = engine._exponential_terms(omega, c, w, e, ed)
        got, done = settling_times(lam, coef, 0.003)
        want = np.array(
            [free_response_settling_time(omega, c, w[None], e[j], ed[j], 0.003) for j in range(n)]
        )
        ok = np.flatnonzero(done)
        assert ok.size >= 0.9 * n
        res = engine.RESOLUTION
        assert np.all(got[ok] <= want[ok] + 2 * res)
        assert np.all(got[:5] == 0.0) and np.all(want[:5] == 0.0)
        period = 2 * np.pi / omega[0]
        for j in ok[5:]:
            after = got[j] + np.linspace(0.0, 2.0 * period, 20001)
            y = np.real(np.exp(after[:, None] * lam[None]) @ coef[j])
            assert np.max(np.abs(y[1:])) <= 0.003
            before = got[j] - np.linspace(0.0, res + 2e-6, 41)
            y = np.real(np.exp(before[:, None] * lam[None]) @ coef[j])
            assert np.max(np.abs(y)) > 0.003


@pytest.mark.parametrize("kind", ["zv", "zvd", "ei"])
def test_interpolated_unit_shapers_against_exact_designs(kind):
    units = UnitShapers.design(kind, 0.01, 0.06)
    z = np.array([0.0113, 0.0271, 0.0342, 0.0599])
    t, a = units(z)
    for i, zz in enumerate(z):
        ref = motion.shaper(kind, frequency_hz=1.0, damping_ratio=float(zz))
        assert np.max(np.abs(t[i] - ref.times)) <= 1e-9  # s at 1 Hz: of the period
        assert np.max(np.abs(a[i] - ref.amplitudes)) <= 1e-9
        assert abs(np.sum(a[i]) - 1.0) <= 1e-13
    # outside the range: the exact design
    t, a = units(np.array([0.1]))
    ref = motion.shaper(kind, frequency_hz=1.0, damping_ratio=0.1)
    np.testing.assert_array_equal(t[0], ref.times)


def test_scheduled_shapers_follow_the_hoisting_rule():
    """The vectorised schedule against scheduled_shaper(schedule="mean"), whose f1 are exact
    modes: they differ by the frequency table's interpolation (13 points over the load range)."""
    crane = Crane().with_elements((1, 2, 4))
    rack = Rack(np.array([10.0, 40.0]), np.array([5.0, 40.0]), io_points=[[0.0, 1.0]])
    plan = Planner(crane, rack)
    hoist = motion.point_to_point(39.0, v_max=1.0, a_max=1.0, j_max=2.0, start=1.0)
    for kind in ("zv", "ei"):
        t, a = plan.scheduled(kind, np.array([10.0, 40.0]), hoist)
        for i, d in enumerate((10.0, 40.0)):
            ref = scheduled_shaper(crane, plan.unshaped(d), hoist, kind, "mean")
            assert np.max(np.abs(t[i] - ref.times)) <= 5e-4 * ref.times[-1]
            assert np.max(np.abs(a[i] - ref.amplitudes)) <= 1e-5


def test_cascade_strategy_reaches_the_target_and_balances_its_work():
    """One move under the cascade drive loop: the fork error (frame error plus deflection at
    the carriage) ends within the band; the trapezoid of F v equals the engine's drive work."""
    assert "cascade" in STRATEGIES
    crane = Crane().with_elements((1, 2, 4))
    rack = Rack(np.array([6.0]), np.array([9.0]), io_points=[[0.0, 1.0]])
    plan = Planner(crane, rack)
    hoist = motion.point_to_point(8.0, v_max=1.0, a_max=1.0, j_max=2.0, start=1.0)
    travel = plan.unshaped(6.0)
    loop = engine.cascade_loop(1.0, 20.0 * crane.total_mass, 10.0 * crane.total_mass)
    leg = engine.closed_loop_leg(crane, travel, hoist, loop, 0.003, 3)
    assert leg["fork_ready"] >= leg["motion_end"]
    res = engine.closed_loop_move(
        crane, travel, hoist, loop, modes=3, dt=0.01, after=leg["fork_ready"] + 5.0, rtol=1e-6
    )
    e = res.position - 6.0 + res.carriage_inclination
    later = res.time > leg["fork_ready"] + 1e-9
    assert np.max(np.abs(e[later])) <= 0.003
    k = int(np.searchsorted(res.time, leg["fork_ready"] - 1e-9))
    assert np.abs(e[k - 1]) > 0.003 or leg["fork_ready"] == leg["motion_end"]
    net = leg["travel_positive"] + leg["travel_negative"]
    assert abs(net - res.drive_work[k]) <= 2e-3 * leg["travel_positive"]


def test_fork_ready_time_on_a_stiffer_plant():
    """Profiles and fork-ready times computed on the model, checked on a plant 3 % stiffer:
    the engine on the plant equals the reference simulation of the plant (fork error within
    1 % of its peak, fork-ready time against the plant's sampled decay); unshaped, the
    fork-ready time moves by less than 5 % of the waiting, the ZVD shaper keeps it at the
    motion end on both (measured: 48.54 -> 48.66 s and 43.64 -> 42.64 s of waiting)."""
    crane = Crane().with_elements((1, 2, 4))
    E = crane.material.youngs_modulus
    plant = replace(crane, material=replace(crane.material, youngs_modulus=1.03 * E))
    rack = Rack(np.array([10.0, 40.0]), np.array([40.0]), io_points=[[0.0, 1.0]])
    plan = Planner(crane, rack)
    hoist = motion.point_to_point(39.0, v_max=1.0, a_max=1.0, j_max=2.0, start=1.0)
    mm, mp = engine.mechanics(crane), engine.mechanics(plant)
    tol = 0.003
    for strategy in ("unshaped", "zvd"):
        trs = plan.travels(strategy, np.array([10.0, 40.0]), hoist)
        bm = engine.propagate(mm, hoist, trs, tol)
        bp, smp = engine.propagate(mp, hoist, trs, tol, keep=True)
        if strategy == "zvd":
            assert np.all(bm.waiting == 0.0) and np.all(bp.waiting == 0.0)
            continue
        assert np.all(np.abs(bp.waiting - bm.waiting) <= 0.05 * bm.waiting)
        # the plant's own reference: the travel profile of the model, simulated on the plant
        j = 1
        prof = plan.unshaped(40.0)
        dt = float(smp["time"][1] - smp["time"][0])
        ref = engine.reference_move(
            plant, prof, hoist, modes=3, rtol=1e-10, dt=dt, after=bp.waiting[j] + 3.0
        )
        n = smp["time"].size
        peak = np.max(np.abs(ref.carriage_inclination))
        assert np.max(np.abs(ref.carriage_inclination[:n] - smp["fork_error"][j])) <= 1e-2 * peak
        after = ref.time >= bp.motion_end[j] - 1e-9
        over = np.flatnonzero(after & (np.abs(ref.carriage_inclination) > tol))
        assert ref.time[over[-1]] <= bp.fork_ready[j] + dt
        assert bp.fork_ready[j] - ref.time[over[-1]] <= 3 * dt


def test_legs_interpolated_along_the_distance(monkeypatch):
    """The interpolation behind ``fastest_samples``, measured on a strategy the engine can
    compute everywhere: the fastest strategy's travels replaced by the ZVD shaper's (no
    linear programs), 13 exact distances over the paper rack's 80 m, every compartment
    against the exact ZVD cycles (measured on 40 x 15: 0.74 s at worst at the lowest levels
    and short distances, 0.004 s on the mean single cycle)."""
    from stackercrane.studies.warehouse import rack_cycles
    from stackercrane.studies.warehouse import strategies as strat

    own = strat.Planner.travels

    def travels(self, strategy, distances, hoist):
        return own(self, "zvd" if strategy == "fastest" else strategy, distances, hoist)

    monkeypatch.setattr(strat.Planner, "travels", travels)
    monkeypatch.setattr(strat.Planner, "prefetch_fastest", lambda self, d, session=None: None)
    crane = Crane()
    rack = Rack.from_dict({"rack": {"length": 80.0, "columns": 20, "levels": 4}}, crane)
    res = rack_cycles(
        crane, rack, ("fastest", "zvd"), cycles=("single",), fastest_samples=13, rigid=False
    )
    got, want = res.single["fastest"], res.single["zvd"]
    scale = float(np.max(want["time"]))
    assert np.max(np.abs(got["time"] - want["time"])) <= 1e-2 * scale
    assert abs(res.mean_single("fastest") - res.mean_single("zvd")) <= 1e-3 * scale
    escale = float(np.max(want["energy"]))
    assert np.max(np.abs(got["energy"] - want["energy"])) <= 2e-2 * escale
