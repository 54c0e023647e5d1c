"""The crane in its warehouse: rack input, compartment moves, fork-ready time, energy, cycles."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from tests.reference.bozer_white import single_command_time

from stackercrane import Crane, motion
from stackercrane.core.validation import ParameterError
from stackercrane.crane.parameters import MastSection
from stackercrane.studies.warehouse import Rack, default_rack, engine, rack_cycles
from stackercrane.studies.warehouse.rack import AxisLimits

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def crane_30m() -> Crane:
    """A 30 m crane that is not the paper's (two sections, other payload)."""
    crane = Crane(sections=(MastSection(10.0, 0.02, 0.002), MastSection(20.0, 0.015, 0.001)))
    lc = crane.lifting_carriage
    return replace(crane, lifting_carriage=replace(lc, payload=900.0))


# ------------------------------------------------------------------ rack input
def test_example_racks_read_and_fit_their_cranes():
    paper = Rack.from_toml(EXAMPLES / "rack_paper.toml", Crane())
    assert paper.shape == (15, 40)
    assert paper.level_positions[0] == 1.0 and paper.level_positions[-1] == 44.0
    c30 = Crane.from_toml(EXAMPLES / "crane_30m.toml")
    r30 = Rack.from_toml(EXAMPLES / "rack_30m.toml", c30)
    assert r30.shape == (10, 30)
    assert np.all(r30.level_positions <= 29.0)
    # the FEM points: I/O + (0.2 L, 2/3 H) and (2/3 L, 0.2 H)
    L, H = r30.extent
    p = r30.fem_targets()
    np.testing.assert_allclose(p[0], [0.2 * L, 1.0 + 2.0 / 3.0 * H], rtol=1e-12)
    np.testing.assert_allclose(p[1], [2.0 / 3.0 * L, 1.0 + 0.2 * H], rtol=1e-12)


def test_rack_defaults_derive_from_the_crane():
    crane = crane_30m()
    rack = Rack.from_dict({"rack": {"length": 40.0, "columns": 8}}, crane)
    lo, hi = crane.lifting_carriage.position_range
    assert rack.level_positions[0] == lo and rack.level_positions[-1] == hi
    assert np.all(np.diff(rack.level_positions) <= 2.0 + 1e-12)
    np.testing.assert_allclose(rack.column_positions, 2.5 + 5.0 * np.arange(8))
    np.testing.assert_array_equal(rack.io, [0.0, lo])


@pytest.mark.parametrize(
    ("data", "names"),
    [
        ({"rack": {"length": 40.0, "columns": 8}, "shelf": {}}, ["shelf"]),
        ({"rack": {"length": 40.0, "columns": 8, "width": 3}}, ["rack.width"]),
        ({"rack": {"length": -1.0, "columns": 8}}, ["rack.length"]),
        ({"rack": {"columns": 8}}, ["rack.length"]),
        ({"rack": {"length": 40.0, "columns": 8}, "fork": {"tolerance": 0.0}}, ["tolerance"]),
        ({"rack": {"length": 40.0, "columns": 8}, "travel": {"v_max": float("inf")}}, ["v_max"]),
        ({"rack": {"length": 40.0, "columns": 8}, "drive": {"recovery": 1.5}}, ["recovery"]),
        (
            {"rack": {"length": 40.0, "columns": 8, "level_positions": [1.0, 50.0]}},
            ["level_positions"],
        ),
        ({"rack": {"column_positions": [3.0, 1.0], "levels": 2}}, ["column_positions"]),
        (
            {
                "rack": {"length": 40.0, "columns": 8},
                "handling": {"pick": -1.0},
                "fork": {"tolerance": -1},
            },
            ["pick_time", "tolerance"],
        ),
    ],
)
def test_bad_rack_input_names_the_parameter(data, names):
    with pytest.raises(ParameterError) as err:
        Rack.from_dict(data, crane_30m())
    text = str(err.value)
    for name in names:
        assert name in text


def test_rack_toml_errors(tmp_path):
    path = tmp_path / "rack.toml"
    path.write_text("[rack\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid TOML"):
        Rack.from_toml(path, Crane())
    path.write_bytes(b"name = '\xff'\n")
    with pytest.raises(ParameterError, match="UTF-8"):
        Rack.from_toml(path, Crane())


# ------------------------------------------------------------------ moves
@pytest.fixture(scope="module")
def moves_30m():
    """Three moves of the 30 m crane while hoisting 2 -> 26 m, and the reference runs."""
    crane = crane_30m()
    hoist = motion.point_to_point(24.0, v_max=1.2, a_max=1.0, j_max=2.0, start=2.0)
    travels = [motion.point_to_point(d, v_max=3.5, a_max=1.2, j_max=2.5) for d in (6.0, 25.0, 55.0)]
    mech = engine.mechanics(crane, 3)
    batch, samples = engine.propagate(mech, hoist, travels, 0.003, keep=True)
    dt = float(samples["time"][1] - samples["time"][0])
    refs = [
        engine.reference_move(crane, tr, hoist, modes=3, rtol=1e-10, dt=dt, after=0.0)
        for tr in travels
    ]
    return crane, hoist, travels, mech, batch, samples, refs


def test_fork_error_equals_the_travel_while_hoisting_simulation(moves_30m):
    """Frame error (zero, held) plus deflection at the carriage, within 1 % of its peak."""
    _c, _h, _t, _m, batch, samples, refs = moves_30m
    for j, ref in enumerate(refs):
        n = min(ref.time.size, samples["time"].size)
        np.testing.assert_allclose(ref.time[:n], samples["time"][:n], rtol=0, atol=1e-9)
        peak = np.max(np.abs(ref.carriage_inclination))
        err = np.max(np.abs(ref.carriage_inclination[:n] - samples["fork_error"][j, :n]))
        assert err <= 1e-2 * peak
        fpeak = np.max(np.abs(ref.drive_force))
        assert np.max(np.abs(ref.drive_force[:n] - samples["drive_force"][j, :n])) <= 1e-2 * fpeak
        # the residual fork error in closed form against the reference's own
        assert abs(batch.residual_fork_error[j] - ref.residual_sway[-1]) <= 1e-2 * peak


def test_fork_ready_time_against_dense_sampling_of_the_decay(moves_30m):
    crane, hoist, travels, _m, batch, _s, _r = moves_30m
    tol = 0.003
    dt = 0.002
    for j, tr in enumerate(travels):
        wait = batch.fork_ready[j] - batch.motion_end[j]
        ref = engine.reference_move(crane, tr, hoist, modes=3, rtol=1e-10, dt=dt, after=wait + 5.0)
        after = ref.time >= batch.motion_end[j] - 1e-9
        over = np.flatnonzero(after & (np.abs(ref.carriage_inclination) > tol))
        last = ref.time[over[-1]] if over.size else batch.motion_end[j]
        # proven bound: no exceedance after the fork-ready time, and the last one is close
        assert last <= batch.fork_ready[j] + dt
        assert batch.fork_ready[j] - last <= 3 * dt


def test_energy_of_a_move(moves_30m):
    """Drive work = change of kinetic and strain energy + damping (reference balance);
    the fast moves' work equals it; hoist work = m_c g Δh."""
    crane, hoist, _t, _mech, batch, _s, refs = moves_30m
    for j, ref in enumerate(refs):
        scale = float(np.max(np.abs(ref.drive_work))) + 1.0
        assert np.max(np.abs(ref.energy_error)) <= 1e-6 * scale
        k = int(np.searchsorted(ref.time, batch.motion_end[j] - 1e-9))
        net = batch.travel_positive[j] + batch.travel_negative[j]
        assert abs(net - ref.drive_work[k]) <= 1e-3 * batch.travel_positive[j]
    mc = crane.lifting_carriage.total_mass
    dh = hoist.distance
    g = crane.model_options.gravity_acceleration
    net_hoist = batch.hoist_positive + batch.hoist_negative
    np.testing.assert_allclose(net_hoist, mc * g * dh, rtol=1e-3)


def test_move_times_are_the_jerk_limited_times_of_both_axes():
    """Against ruckig: the motion ends when the slower axis, each time-optimal, ends."""
    ruckig = pytest.importorskip("ruckig")
    crane = crane_30m()
    rack = default_rack(
        crane,
        columns=3,
        length=30.0,
        travel=AxisLimits(3.5, 1.2, 2.5),
        hoist=AxisLimits(1.2, 1.0, 2.0),
    )
    res = rack_cycles(crane, rack, (), cycles=("single",), rigid=True)
    x0, h0 = rack.io
    for i, h in enumerate(rack.level_positions):
        for k, x in enumerate(rack.column_positions):
            inp = ruckig.InputParameter(2)
            inp.current_position = [x0, h0]
            inp.target_position = [x, h]
            inp.max_velocity = [3.5, 1.2]
            inp.max_acceleration = [1.2, 1.0]
            inp.max_jerk = [2.5, 2.0]
            inp.synchronization = ruckig.Synchronization.No
            traj = ruckig.Trajectory(2)
            ruckig.Ruckig(2).calculate(inp, traj)
            expected = 2.0 * traj.duration + rack.pick_time + rack.drop_time
            got = res.single["rigid"]["time"][i, k]
            assert abs(got - expected) <= 1e-9 * expected


def test_rigid_limit_is_bozer_and_white():
    """Very large acceleration and jerk: the mean single cycle over a fine uniform grid
    is E[SC] of Bozer & White plus the handling times, within the grid's error."""
    crane = crane_30m()
    L, H = 60.0, 28.0
    nx, nh = 40, 20
    x = (np.arange(nx) + 0.5) * L / nx
    h = 1.0 + (np.arange(nh) + 0.5) * H / nh
    rack = Rack(
        x,
        h,
        io_points=[[0.0, 1.0]],
        pick_time=4.0,
        drop_time=3.0,
        travel=AxisLimits(3.0, 1e5, 1e9),
        hoist=AxisLimits(1.0, 1e5, 1e9),
    )
    res = rack_cycles(crane, rack, (), cycles=("single",), rigid=True)
    expected = single_command_time(L, H, 3.0, 1.0) + 7.0
    # midpoint rule on a kinked integrand: error O(1/n²) of the cycle time
    assert abs(res.mean_single("rigid") - expected) <= 2.0 / nh**2 * expected


def test_cycles_throughput_and_sway_cost_on_a_small_rack():
    crane = crane_30m()
    rack = Rack(
        np.array([10.0, 30.0]),
        np.array([2.0, 24.0]),
        io_points=[[0.0, 1.0]],
        travel=AxisLimits(3.5, 1.2, 2.5),
        hoist=AxisLimits(1.2, 1.0, 2.0),
    )
    res = rack_cycles(crane, rack, ("unshaped", "zv"), level_pairs=3, column_pairs=2, seed=1)
    s = res.summary()
    for name in ("unshaped", "zv", "rigid"):
        row = s[name]
        assert row["single_throughput_per_h"] == pytest.approx(3600.0 / row["mean_single_cycle_s"])
        assert row["mean_dual_cycle_s"] > row["mean_single_cycle_s"]
        assert row["single_energy_kwh"] > 0.0
    # a mast that sways cannot beat the rigid one; waiting is part of the cost
    for name in ("unshaped", "zv"):
        assert s[name]["mean_single_cycle_s"] >= s["rigid"]["mean_single_cycle_s"] - 1e-9
        assert s[name]["sway_cost_single_s"] >= 0.0
    # shaping removes most of the fork's waiting on this crane
    assert s["zv"]["mean_fork_waiting_s"] < s["unshaped"]["mean_fork_waiting_s"]
    # the same seed gives the same Monte Carlo estimate
    again = rack_cycles(
        crane, rack, ("zv",), cycles=("single", "dual"), level_pairs=3, column_pairs=2, seed=1
    )
    assert again.dual["zv"]["time"] == res.dual["zv"]["time"]


def test_bad_strategies_and_cycles():
    crane = crane_30m()
    rack = default_rack(crane, columns=2, length=10.0)
    with pytest.raises(ParameterError, match="strategies"):
        rack_cycles(crane, rack, ("zv", "warp"))
    with pytest.raises(ParameterError, match="cycles"):
        rack_cycles(crane, rack, ("zv",), cycles=("triple",))


# ------------------------------------------------------------------ backends
def _small_rack() -> Rack:
    return Rack(
        np.array([8.0, 20.0, 34.0]),
        np.array([2.0, 15.0, 26.0]),
        io_points=[[0.0, 1.0]],
        travel=AxisLimits(3.5, 1.2, 2.5),
        hoist=AxisLimits(1.2, 1.0, 2.0),
    )


def test_every_backend_gives_the_same_cycles():
    """Serial, two local processes and a two-worker Dask cluster: the same numbers, bit for
    bit (the legs are cut into other tasks than the serial order, the unit shaper designs
    cover one damping range whatever leg comes first, every backend has one BLAS thread)."""
    crane, rack = crane_30m(), _small_rack()
    opts = {"strategies": ("unshaped", "zvd"), "level_pairs": 3, "column_pairs": 2, "seed": 3}
    serial = rack_cycles(crane, rack, **opts)
    seen: list[tuple[int, int]] = []
    procs = rack_cycles(
        crane,
        rack,
        backend="processes",
        workers=2,
        progress=lambda d, t: seen.append((d, t)),
        **opts,
    )
    dask = rack_cycles(crane, rack, backend="dask", workers=2, **opts)
    for other in (procs, dask):
        assert other.strategies == serial.strategies
        for s in serial.strategies:
            for key, value in serial.single[s].items():
                np.testing.assert_array_equal(other.single[s][key], value)
            assert other.dual[s] == serial.dual[s]
            assert other.fem[s] == serial.fem[s]
    # the progress counts batches of legs up to their total
    assert seen[-1][0] == seen[-1][1] and [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_bad_backend_names_the_parameter():
    crane, rack = crane_30m(), _small_rack()
    with pytest.raises(ParameterError, match="backend"):
        rack_cycles(crane, rack, ("zv",), backend="cluster")
    with pytest.raises(ParameterError, match="workers"):
        rack_cycles(crane, rack, ("zv",), backend="processes", workers=0)
    with pytest.raises(ParameterError, match="scheduler"):
        rack_cycles(crane, rack, ("zv",), scheduler="not an address")


def test_fastest_strategy_on_worker_processes():
    """The robust fastest move over a rack, its linear programs on two processes: every leg's
    travel takes the time of ``fastest_move`` for its distance, computed here on its own
    (no payload, so that the laden and the empty crane are the same crane), and each single
    cycle is the later of travel and hoist twice, plus the handling and the fork's waiting."""
    from stackercrane.control.fastest import fastest_move

    crane = crane_30m()
    crane = replace(crane, lifting_carriage=replace(crane.lifting_carriage, payload=0.0))
    travel_limits, hoist_limits = AxisLimits(3.0, 1.0, 2.0), AxisLimits(1.2, 1.0, 2.0)
    rack = Rack(
        np.array([12.0]),
        np.array([3.0, 20.0]),
        io_points=[[0.0, 1.0]],
        travel=travel_limits,
        hoist=hoist_limits,
    )
    res = rack_cycles(crane, rack, ("fastest",), cycles=("single",), backend="processes", workers=2)
    lv = rack.level_positions
    hs = sorted({float(lv[0]), float(lv[lv.size // 2]), float(lv[-1])})
    models = [crane.model(load_position=h) for h in hs]
    travel = fastest_move(
        models, 12.0, travel_limits.as_tuple(), rack.tolerance, hs, relaxation_bound=False
    )
    t_travel = travel.profile.duration
    got = res.single["fastest"]
    for i, h in enumerate(lv):
        t_hoist = motion.point_to_point(
            float(h) - 1.0, v_max=1.2, a_max=1.0, j_max=2.0, start=1.0
        ).duration
        expected = 2.0 * max(t_travel, t_hoist) + rack.pick_time + rack.drop_time
        assert got["time"][i, 0] == pytest.approx(expected + got["waiting"][i, 0], abs=1e-9)
    assert np.all(got["time"] >= res.single["rigid"]["time"] - 1e-9)
