"""The mast as a structure over the warehouse cycles: the batched engine's internal forces,
wheel loads and traction against travel while hoisting, the rack's worst loads, the
traction constraint and the fatigue of the rack's duty (against hand counts and against
the reference simulation of a plant 3 % stiffer than the model)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import stackercrane
from stackercrane import Crane, ParameterError, motion
from stackercrane.crane.sections import RectangularHollowSection as Rhs
from stackercrane.structure.fatigue import SNCurve, damage
from stackercrane.structure.wheel_loads import WheelLoads
from stackercrane.studies.warehouse import Rack, engine, rack_cycles, rack_fatigue
from stackercrane.studies.warehouse.duty import cycle_damage
from stackercrane.studies.warehouse.strategies import Planner

#: the engine's samples against the reference: the documented 2e-4 of the peak of the fork
#: error and the drive force (the same states through bounded rows), measured 2.6e-4 on the
#: moment and the wheel load of the paper's crane, with a factor 2 for the other cranes
SAMPLE_TOL = 5e-4
#: wheel geometry under which no wheel lifts in these moves (the traction is defined)
WHEELS = WheelLoads(wheelbase=9.0, mast_offset=0.3, friction_coefficient=0.3)


def _with_sections(crane: Crane, shapes) -> Crane:
    sections = tuple(s.with_shape(r) for s, r in zip(crane.sections, shapes, strict=True))
    return replace(crane, sections=sections)


def _paper() -> Crane:
    return Crane().with_elements((1, 3, 8))


def _crane_30m() -> Crane:
    base = Crane.from_toml(_examples() / "crane_30m.toml")
    return _with_sections(base, (Rhs(0.7, 0.5, 0.012), Rhs(0.6, 0.4, 0.010))).with_elements((3, 6))


def _examples():
    from pathlib import Path

    return Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    ("make", "distance", "h0", "h1", "z"),
    [(_paper, 36.0, 2.0, 30.0, 15.0), (_crane_30m, 24.0, 25.0, 2.0, 10.0)],
    ids=["paper", "30m"],
)
def test_batched_loads_against_travel_while_hoisting(make, distance, h0, h1, z):
    """Moment, shear (and stress) at the foot and at z, the wheel loads and the traction of
    an unshaped move with the load hoisted: the engine's samples and its peaks over the move
    and the decay up to the fork-ready time, against the reference (DOP853, rtol 1e-10)
    sampled every 0.5 ms and read at the engine's samples."""
    crane = make()
    mech = engine.mechanics(crane, 3, (z,), WHEELS)
    hoist = motion.point_to_point(h1 - h0, v_max=1.0, a_max=0.8, j_max=2.0, start=h0)
    travel = motion.point_to_point(distance, v_max=3.0, a_max=1.0, j_max=2.0)
    b, smp = engine.propagate(mech, hoist, [travel], 0.003, keep=True)
    ref = engine.reference_move(
        crane,
        travel,
        hoist,
        modes=3,
        rtol=1e-10,
        dt=5e-4,
        after=float(b.waiting[0]) + 0.5,
        internal_forces=[0.0, z],
        wheel_loads=WHEELS,
    )
    st = ref.structure
    t = smp["time"]
    during = t <= b.motion_end[0]
    loads = smp["loads"][0]  # (2k + 1, n): moments, shears, front wheel load - static
    front0 = st.static_wheel_loads[0]
    rows = {
        "bending_moment_0": loads[0],
        f"bending_moment_{z:g}": loads[1],
        "shear_force_0": loads[2],
        f"shear_force_{z:g}": loads[3],
        "wheel_load_front": loads[4] + front0,
    }
    ready = st.time <= b.fork_ready[0] + 1e-9
    for name, got in rows.items():
        y = st.column(name)
        at = np.interp(t[during], st.time, y)
        scale = np.max(np.abs(y - (front0 if name == "wheel_load_front" else 0.0)))
        assert np.max(np.abs(got[during] - at)) <= SAMPLE_TOL * scale, name
    # the static wheel loads: the same formula's constant, and their sum the weight
    f0, r0 = mech.loads.static(mech.mc)
    weight = crane.total_mass * crane.model_options.gravity_acceleration
    assert abs(f0 - front0) <= 1e-12 * weight
    assert abs(f0 + r0 - weight) <= 1e-12 * weight
    # the peaks over the move and its decay up to the fork-ready time
    for i, name in enumerate(("bending_moment_0", f"bending_moment_{z:g}")):
        ref_peak = np.max(np.abs(st.column(name)[ready]))
        assert abs(b.peak_moment[0, i] - ref_peak) <= SAMPLE_TOL * ref_peak
    ref_shear = np.max(np.abs(st.column("shear_force_0")[ready]))
    assert abs(b.peak_shear[0, 0] - ref_shear) <= SAMPLE_TOL * ref_shear
    front = st.column("wheel_load_front")[ready]
    dev = np.max(np.abs(front - front0))
    assert abs(b.min_wheel_load[0, 0] - np.min(front)) <= SAMPLE_TOL * dev
    margin = st.column("lift_margin")[ready]
    assert abs(b.min_lift_margin[0] - np.min(margin)) <= SAMPLE_TOL * np.max(np.abs(1.0 - margin))
    util = st.column("traction_utilisation")[ready]
    assert abs(b.peak_traction[0] - np.max(util)) <= SAMPLE_TOL * np.max(util)
    W = mech.loads.section_modulus
    if crane.sections[0].section_modulus is None:
        assert np.all(np.isnan(b.peak_stress))
    else:
        ref_stress = np.max(np.abs(st.column("stress_0")[ready]))
        assert abs(b.peak_stress[0, 0] - ref_stress) <= SAMPLE_TOL * ref_stress
        np.testing.assert_allclose(b.peak_stress[0], b.peak_moment[0] / W, rtol=1e-15)


def test_hoist_alone_leaves_the_mast_at_rest():
    """Without travel the hoist does not excite the mast (the drive holds the frame): no
    moment, the wheel loads stay the static ones (W/2 ± g m_mast e / L with the carriage at
    the mast axis), the lift margin 1 and no drive force."""
    crane = _paper()
    wheels = WheelLoads(wheelbase=5.0, mast_offset=0.4)
    mech = engine.mechanics(crane, 3, (), wheels)
    hoist = motion.point_to_point(30.0, v_max=1.0, a_max=1.0, j_max=2.0, start=2.0)
    b = engine.propagate(mech, hoist, [None], 0.003)
    assert b.peak_moment[0, 0] == 0.0 and b.peak_shear[0, 0] == 0.0
    assert b.min_lift_margin[0] == 1.0 and b.peak_traction[0] == 0.0
    g = crane.model_options.gravity_acceleration
    m_mast = crane.total_mass - crane.bottom_frame.mass
    W = g * crane.total_mass
    shift = g * m_mast * wheels.mast_offset / wheels.wheelbase
    np.testing.assert_allclose(b.min_wheel_load[0], [W / 2 + shift, W / 2 - shift], rtol=1e-12)


def test_rack_worst_loads_and_the_traction_constraint():
    """The summary's worst loads are the worst compartments'; the traction is counted against
    μ without changing the moves: the cycle times are the same, the utilisation scales as
    1/μ, none slips at a large μ and every compartment at a small one."""
    crane = _crane_30m()
    rack = Rack(np.array([6.0, 18.0]), np.array([2.0, 20.0]), io_points=[[0.0, 2.0]])
    strong = replace(WHEELS, friction_coefficient=2.0)
    weak = replace(WHEELS, friction_coefficient=0.05)
    opts = {"cycles": ("single",), "rigid": True, "heights": (10.0,)}
    free = rack_cycles(crane, rack, ("zv",), traction=False, **opts)
    a = rack_cycles(crane, rack, ("zv",), traction=strong, **opts)
    c = rack_cycles(crane, rack, ("zv",), traction=weak, **opts)
    for s in ("zv", "rigid"):
        np.testing.assert_array_equal(a.single[s]["time"], free.single[s]["time"])
        ua, uc = a.single[s]["peak_traction"], c.single[s]["peak_traction"]
        np.testing.assert_allclose(ua * 2.0, uc * 0.05, rtol=1e-12)
        sa, sc = a.summary()[s], c.summary()[s]
        assert "traction_violation_compartments" not in free.summary()[s]
        assert sa["traction_violation_compartments"] == 0.0 and np.max(ua) < 1.0
        assert sc["traction_violation_compartments"] == rack.size and np.min(uc) > 1.0
        single = a.single[s]
        assert sa["peak_foot_moment_nm"] == np.max(single["peak_foot_moment"])
        assert sa["peak_stress_10_pa"] == np.max(single["peak_stresses"][..., 1])
        assert sa["min_lift_margin"] == np.min(single["min_lift_margin"])
        assert sa["min_front_wheel_load_n"] == np.min(single["min_front_wheel_load"])
        assert sa["min_rear_wheel_load_n"] == np.min(single["min_rear_wheel_load"])
        assert sa["drive_lift_compartments"] == 0.0  # a 9 m wheelbase: no wheel lifts
        assert sa["peak_traction_utilisation"] == np.max(ua)
    # the rigid mast's quasi-static moment is smaller than the swaying mast's
    assert a.summary()["rigid"]["peak_foot_moment_nm"] < a.summary()["zv"]["peak_foot_moment_nm"]


def test_cycle_damage_of_a_constant_amplitude_history_by_hand():
    """n cycles of range 2A between rests: rainflow counts n cycles of 2A, D = n / N_R(2A)
    with N_R = N_C (Δσ_C / (γ_Ff γ_Mf 2A))^m₁ above the fatigue limit."""
    curve = SNCurve(detail_category=71e6)
    A, n = 60e6, 7
    leg = np.concatenate(([0.0], np.tile([A, -A], n), [0.0]))
    s = curve.load_factor * curve.resistance_factor * 2 * A
    assert s >= curve.fatigue_limit
    hand = n / (curve.reference_cycles * (curve.detail_category / s) ** curve.slope)
    assert math.isclose(cycle_damage([leg], curve), hand, rel_tol=1e-12)
    # two legs joined at the static stress: the cycles of both
    half = np.concatenate(([0.0], np.tile([A, -A], 3), [0.0]))
    got = cycle_damage([half, leg[: 2 * (n - 3) + 1]], curve)
    assert math.isclose(got, hand, rel_tol=1e-12)


def _small_rack() -> Rack:
    return Rack(np.array([8.0, 20.0]), np.array([3.0, 24.0]), io_points=[[0.0, 2.0]])


def test_life_scales_with_the_curve_slope():
    """With the knee of the curve far below every range, the life is ∝ Δσ_C^m: a detail
    category 1.3 times higher gives 1.3^m the life, for m = 3 and m = 4; doubling the
    cycles per hour halves it."""
    crane = _crane_30m()
    rack = _small_rack()
    lives = {}
    for m in (3.0, 4.0):
        for cat in (50e6, 65e6):
            curve = SNCurve(cat, slope=m, fatigue_limit_cycles=1e15, cut_off_cycles=1e16)
            res = rack_fatigue(crane, rack, ("unshaped",), curve=curve, cycles=("single",))
            lives[(m, cat)] = res.life_years("unshaped")
        ratio = lives[(m, 65e6)] / lives[(m, 50e6)]
        np.testing.assert_allclose(ratio, 1.3**m, rtol=1e-9)
    curve = SNCurve(50e6)
    one = rack_fatigue(crane, rack, ("zv",), curve=curve, cycles=("single",), cycles_per_hour=20)
    two = rack_fatigue(crane, rack, ("zv",), curve=curve, cycles=("single",), cycles_per_hour=40)
    np.testing.assert_allclose(two.life_years("zv"), 0.5 * one.life_years("zv"), rtol=1e-12)


def test_rack_fatigue_on_a_stiffer_plant_against_the_reference():
    """Profiles planned on the model, run on a plant 3 % stiffer: the damage of one
    compartment's storage and retrieval cycles (unshaped, the decay counted; two modes kept
    for speed, in both) against the
    reference simulation of the plant's four legs, each with its decay up to the fork-ready
    time plus the handling, counted by rainflow; the damage ∝ range^3..5, so the samples'
    5e-4 become at most 3e-3 of the damage."""
    model = _crane_30m()
    E = model.material.youngs_modulus
    plant = replace(model, material=replace(model.material, youngs_modulus=1.03 * E))
    rack = Rack(np.array([16.0]), np.array([22.0]), io_points=[[0.0, 2.0]])
    curve = SNCurve(40e6)
    kw = {"curve": curve, "cycles": ("single",), "modes": 2}
    res = rack_fatigue(model, rack, ("unshaped",), plant=plant, **kw)
    plan = Planner(model, rack)
    travel = plan.unshaped(16.0)
    W = res.section_modulus[0]
    lc = plant.lifting_carriage
    empty = replace(plant, lifting_carriage=replace(lc, payload=0.0))
    tol = rack.tolerance

    def leg(crane: Crane, h0: float, h1: float, handling: float) -> np.ndarray:
        hoist = motion.point_to_point(h1 - h0, v_max=1.0, a_max=1.0, j_max=2.0, start=h0)
        ref = engine.reference_move(
            crane, travel, hoist, modes=2, rtol=1e-9, dt=1e-3, after=40.0, internal_forces=[0.0]
        )
        e = ref.carriage_inclination
        over = np.flatnonzero((ref.time >= ref.motion_end - 1e-9) & (np.abs(e) > tol))
        ready = ref.time[over[-1] + 1] if over.size else ref.motion_end
        keep = ref.time <= ready + handling
        assert ref.time[-1] > ready + handling  # the span covers the decay kept
        return ref.structure.column("stress_0")[keep]

    pick, drop = rack.pick_time, rack.drop_time
    storage = [leg(plant, 2.0, 22.0, drop), leg(empty, 22.0, 2.0, pick)]
    retrieval = [leg(empty, 2.0, 22.0, pick), leg(plant, 22.0, 2.0, drop)]

    def count(parts):
        hist = np.concatenate([np.concatenate(([0.0], p)) for p in parts] + [np.zeros(1)])
        return damage(hist, curve, repeated=True)

    hand = 0.5 * (count(storage) + count(retrieval))
    got = res.single_damage["unshaped"][0, 0, 0]
    assert abs(got - hand) <= 3e-3 * hand
    assert res.heights[0] == 0.0 and W > 0.0
    # the model's own damage differs (the decay of the plant is not the model's)
    nominal = rack_fatigue(model, rack, ("unshaped",), **kw)
    assert nominal.single_damage["unshaped"][0, 0, 0] != got


def test_dual_cycles_use_the_pairs_of_rack_cycles():
    """The dual-command estimate draws the same pairs as rack_cycles: the same mean dual
    cycle time from the same seed."""
    crane = _crane_30m()
    rack = _small_rack()
    kw = {"level_pairs": 3, "column_pairs": 2, "seed": 5}
    cyc = rack_cycles(crane, rack, ("zv",), cycles=("single", "dual"), rigid=False, **kw)
    fat = rack_fatigue(crane, rack, ("zv",), cycles=("single", "dual"), **kw)
    assert math.isclose(fat.mean_dual_cycle["zv"], cyc.dual["zv"]["time"], rel_tol=1e-12)
    assert math.isclose(fat.mean_single_cycle["zv"], cyc.mean_single("zv"), rel_tol=1e-12)
    assert fat.samples == cyc.samples == 6
    row = fat.summary()["zv"]
    assert row["dual_cycles_per_h"] == 3600.0 / cyc.dual["zv"]["time"]
    assert np.all(fat.dual_damage["zv"] > 0.0)


def test_rack_fatigue_on_processes_equals_serial():
    """The batches of legs on two local processes give the serial numbers bit for bit."""
    crane = _crane_30m()
    rack = _small_rack()
    kw = {"heights": (10.0,), "level_pairs": 2, "column_pairs": 2, "rigid": True}
    serial = rack_fatigue(crane, rack, ("zv",), **kw)
    procs = rack_fatigue(crane, rack, ("zv",), backend="processes", workers=2, **kw)
    for s in ("zv", "rigid"):
        np.testing.assert_array_equal(procs.single_damage[s], serial.single_damage[s])
        np.testing.assert_array_equal(procs.dual_damage[s], serial.dual_damage[s])
        assert procs.mean_single_cycle[s] == serial.mean_single_cycle[s]


def test_rack_fatigue_bad_input():
    crane = _crane_30m()
    rack = _small_rack()
    with pytest.raises(ParameterError, match="section modulus"):
        rack_fatigue(_paper(), Rack(np.array([8.0]), np.array([10.0])), ("zv",))
    with pytest.raises(ParameterError, match="cascade"):
        rack_fatigue(crane, rack, ("cascade",))
    with pytest.raises(ParameterError, match="hours_per_year"):
        rack_fatigue(crane, rack, ("zv",), hours_per_year=9000.0)
    with pytest.raises(ParameterError, match="decay_fraction"):
        rack_fatigue(crane, rack, ("zv",), decay_fraction=1.5)
    with pytest.raises(ParameterError, match="traction"):
        rack_cycles(crane, rack, ("zv",), traction=0.3)
    assert stackercrane.rack_fatigue is rack_fatigue


# ------------------------------------------------------------------ the cycles command
CLI_CRANE = """name = "30 m crane with hollow sections"
[[mast.sections]]
length = 10.0
shape = "rhs"
width = 0.7
depth = 0.5
thickness = 0.012
elements = 3
[[mast.sections]]
length = 20.0
shape = "rhs"
width = 0.6
depth = 0.4
thickness = 0.010
elements = 6
[lifting_carriage]
payload = 900.0
position_range = [1.0, 29.0]
"""

CLI_RACK = """name = "rack 2 x 2"
[rack]
column_positions = [8.0, 20.0]
level_positions = [3.0, 24.0]
[io]
points = [[0.0, 2.0]]
"""


def _cli_inputs(tmp_path):
    crane, rack = tmp_path / "crane.toml", tmp_path / "rack.toml"
    crane.write_text(CLI_CRANE, encoding="utf-8")
    rack.write_text(CLI_RACK, encoding="utf-8")
    return ["cycles", "--config", str(crane), "--rack", str(rack), "--strategies", "zv"]


def test_cycles_command_fatigue_and_traction(tmp_path, capsys):
    """--fatigue --traction --heights: the JSON carries the worst loads and the lives of
    rack_fatigue, strategies.csv a life column per height, the compartment CSV the peaks."""
    import csv
    import json

    from stackercrane.cli import main

    base = _cli_inputs(tmp_path)
    more = ["--cycles", "single,dual", "--level-pairs", "2", "--column-pairs", "2", "--quiet"]
    more += ["--fatigue", "--traction", "--heights", "10", "--hours-per-year", "4000"]
    out = tmp_path / "out"
    assert main([*base, *more, "--json", "--out", str(out), "--format", "none"]) == 0
    data = json.loads(capsys.readouterr().out)
    row = data["strategies"]["zv"]
    for key in ("peak_foot_moment_nm", "peak_foot_stress_pa", "peak_stress_10_pa"):
        assert row[key] > 0.0
    assert "traction_violation_compartments" in row
    fat = data["fatigue"]
    assert fat["hours_per_year"] == 4000.0 and fat["heights_m"] == [0.0, 10.0]
    crane = Crane.from_toml(tmp_path / "crane.toml")
    rack = Rack.from_toml(tmp_path / "rack.toml", crane)
    ref = rack_fatigue(
        crane,
        rack,
        ("zv",),
        heights=(10.0,),
        hours_per_year=4000.0,
        level_pairs=2,
        column_pairs=2,
        rigid=True,
    )
    life = ref.life_years("zv")
    assert fat["strategies"]["zv"]["single_life_0_years"] == life[0]
    with open(out / "strategies.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["single_life_10_years"]) == life[1]
    with open(out / "cycles_zv.csv", encoding="utf-8") as fh:
        comp = list(csv.DictReader(fh))
    cyc = rack_cycles(crane, rack, ("zv",), cycles=("single",), heights=(10.0,))
    got = np.array([float(r["peak_foot_stress_pa"]) for r in comp])
    np.testing.assert_array_equal(got, cyc.single["zv"]["peak_foot_stress"].ravel())


@pytest.mark.parametrize(
    ("more", "needle"),
    [
        (("--fatigue", "--detail-category", "-3"), "--detail-category"),
        (("--fatigue", "--hours-per-year", "9000"), "--hours-per-year"),
        (("--heights", "40"), "heights"),
        (("--fatigue", "--strategies", "cascade"), "cascade"),
    ],
)
def test_cycles_command_bad_structure_options_exit_2(tmp_path, capsys, more, needle):
    from stackercrane.cli import main

    assert main([*_cli_inputs(tmp_path), "--quiet", "--cycles", "single", *more]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_cycles_command_fatigue_needs_section_moduli(tmp_path, capsys):
    from stackercrane.cli import main

    args = _cli_inputs(tmp_path)
    (tmp_path / "crane.toml").write_text(
        CLI_CRANE.replace('shape = "rhs"', "area = 0.02\nsecond_moment = 0.002")
        .replace("width = 0.7\n", "")
        .replace("width = 0.6\n", "")
        .replace("depth = 0.5\n", "")
        .replace("depth = 0.4\n", "")
        .replace("thickness = 0.012\n", "")
        .replace("thickness = 0.010\n", ""),
        encoding="utf-8",
    )
    assert main([*args, "--quiet", "--cycles", "single", "--fatigue"]) == 2
    err = capsys.readouterr().err
    assert "section modulus" in err and len(err.strip().splitlines()) == 1
