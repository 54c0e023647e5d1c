"""``stackercrane cycles`` as a user runs it: outputs, JSON, files all or none, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from stackercrane.cli import main

RACK = """name = "test rack 2 x 2"
[rack]
column_positions = [10.0, 30.0]
level_positions = [2.0, 24.0]
[io]
points = [[0.0, 1.0]]
[handling]
pick = 4.0
drop = 3.0
[travel]
v_max = 3.5
a_max = 1.2
j_max = 2.5
[hoist]
v_max = 1.2
a_max = 1.0
j_max = 2.0
"""

CRANE = """name = "test crane 30 m"
[[mast.sections]]
length = 10.0
area = 0.02
second_moment = 0.002
[[mast.sections]]
length = 20.0
area = 0.015
second_moment = 0.001
[lifting_carriage]
payload = 900.0
position_range = [1.0, 29.0]
"""

#: the JSON keys every strategy must report (issue: the planner's numbers)
KEYS = (
    "mean_single_cycle_s",
    "mean_dual_cycle_s",
    "mean_dual_cycle_ci_s",
    "fem_single_cycle_s",
    "fem_double_cycle_s",
    "single_throughput_per_h",
    "dual_throughput_per_h",
    "single_energy_kwh",
    "dual_energy_kwh",
    "worst_fork_waiting_s",
    "sway_cost_throughput_per_h",
)


def _inputs(folder: Path) -> tuple[Path, Path]:
    crane, rack = folder / "crane.toml", folder / "rack.toml"
    crane.write_text(CRANE, encoding="utf-8")
    rack.write_text(RACK, encoding="utf-8")
    return crane, rack


def _args(crane: Path, rack: Path, *more: str) -> list[str]:
    return [
        "cycles",
        "--config",
        str(crane),
        "--rack",
        str(rack),
        "--strategies",
        "unshaped,zv",
        "--level-pairs",
        "3",
        "--column-pairs",
        "2",
        "--elements",
        "2,4",
        *more,
    ]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One run with every output, its JSON and stderr."""
    folder = tmp_path_factory.mktemp("cycles")
    crane, rack = _inputs(folder)
    out = folder / "out"
    import contextlib
    import io

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(_args(crane, rack, "--out", str(out), "--json"))
    assert code == 0, stderr.getvalue()
    return folder, out, json.loads(stdout.getvalue()), stderr.getvalue()


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_json_lists_every_number_per_strategy(run):
    _, _, data, _ = run
    assert list(data["strategies"]) == ["unshaped", "zv", "rigid"]
    assert data["compartments"] == 4 and data["dual_samples"] == 6
    for name, row in data["strategies"].items():
        for key in KEYS:
            assert np.isfinite(row[key]), (name, key)
        assert row["single_throughput_per_h"] == pytest.approx(3600.0 / row["mean_single_cycle_s"])
        assert row["dual_throughput_per_h"] == pytest.approx(3600.0 / row["mean_dual_cycle_s"])
    rigid = data["strategies"]["rigid"]
    for name in ("unshaped", "zv"):
        row = data["strategies"][name]
        cost = rigid["single_throughput_per_h"] - row["single_throughput_per_h"]
        assert row["sway_cost_throughput_per_h"] == pytest.approx(cost, abs=1e-9)
        assert cost >= 0.0
    assert rigid["worst_fork_waiting_s"] == 0.0


def test_progress_bar_on_stderr(run):
    _, _, _, err = run
    assert "batches of moves" in err and err.endswith("\n")
    last = err.strip().split("\r")[-1]
    done, total = last.split("]")[1].split()[0].split("/")
    assert done == total


def test_compartment_csv_rigid_times_are_the_jerk_limited_times(run):
    """The rigid mast's cycle per compartment: both axes time-optimal, against ruckig."""
    ruckig = pytest.importorskip("ruckig")
    _, out, _, _ = run
    header, table = _csv(out / "cycles_rigid.csv")
    assert header[:4] == ["level", "column", "x_m", "h_m"]
    assert "single_cycle_time_s" in header and "cycle_energy_j" in header
    col = {h: table[:, i] for i, h in enumerate(header)}
    np.testing.assert_array_equal(col["x_m"], [10.0, 30.0, 10.0, 30.0])
    np.testing.assert_array_equal(col["h_m"], [2.0, 2.0, 24.0, 24.0])
    for x, h, got in zip(col["x_m"], col["h_m"], col["single_cycle_time_s"], strict=True):
        inp = ruckig.InputParameter(2)
        inp.current_position, inp.target_position = [0.0, 1.0], [x, h]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [3.5, 1.2], [1.2, 1.0], [2.5, 2.0]
        inp.synchronization = ruckig.Synchronization.No
        traj = ruckig.Trajectory(2)
        ruckig.Ruckig(2).calculate(inp, traj)
        expected = 2.0 * traj.duration + 4.0 + 3.0
        assert abs(got - expected) <= 1e-9 * expected


def test_files_agree_with_each_other(run):
    """CSV per compartment, strategies.csv, summary.json and the NetCDF tell one story."""
    xr = pytest.importorskip("xarray")
    _, out, data, _ = run
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "cycles.nc",
            "cycles_rigid.csv",
            "cycles_unshaped.csv",
            "cycles_zv.csv",
            "rack_cycle_time.png",
            "rack_distribution.png",
            "rack_strategies.png",
            "rack_waiting.png",
            "strategies.csv",
            "summary.json",
        ]
    )
    assert sorted(Path(p).name for p in data["files"]) == names
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["strategy_index"] == ["unshaped", "zv", "rigid"]
    sh, st = _csv(out / "strategies.csv")
    ds = xr.open_dataset(out / "cycles.nc", engine="h5netcdf")
    try:
        assert ds.attrs["Conventions"] == "CF-1.10"
        assert list(ds["strategy"].values) == ["unshaped", "zv", "rigid"]
        np.testing.assert_array_equal(ds["load_position"].values, [2.0, 24.0])
        assert ds["load_position"].attrs["standard_name"] == "height"
        for v in ds.data_vars.values():
            assert v.attrs["units"] and v.attrs["long_name"]
        for i, s in enumerate(summary["strategy_index"]):
            header, table = _csv(out / f"cycles_{s}.csv")
            t = table[:, header.index("single_cycle_time_s")]
            np.testing.assert_array_equal(ds["single_cycle_time"].values[i].ravel(), t)
            row = data["strategies"][s]
            assert row["mean_single_cycle_s"] == pytest.approx(np.mean(t), rel=1e-14)
            assert row["worst_fork_waiting_s"] == pytest.approx(
                np.max(table[:, header.index("worst_fork_waiting_time_s")]), rel=1e-14
            )
            assert st[i, 0] == i
            for key in ("mean_single_cycle_s", "fem_double_cycle_s", "dual_energy_kwh"):
                assert st[i, sh.index(key)] == row[key] == summary["strategies"][s][key]
            assert float(ds["mean_dual_cycle_time"].values[i]) == row["mean_dual_cycle_s"]
    finally:
        ds.close()


def test_text_output_and_single_cycles_only(tmp_path, capsys):
    crane, rack = _inputs(tmp_path)
    args = _args(crane, rack, "--cycles", "single", "--quiet")
    assert main(args) == 0
    cap = capsys.readouterr()
    assert cap.err == ""
    tables = cap.out.split("\n\n")
    lines = tables[1].splitlines()  # the cycles table (the mast's loads follow)
    rows = {ln.split()[0]: ln.split() for ln in lines if ln.split()[:1] in (["unshaped"], ["zv"])}
    assert set(rows) == {"unshaped", "zv"}
    assert rows["zv"][3] == "-"  # no dual cycle asked for
    loads = {ln.split()[0] for ln in tables[3].splitlines()[1:-1]}
    assert loads == {"unshaped", "zv", "rigid"}  # the mast's worst loads per strategy
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crane.toml", "rack.toml"]


def test_worker_processes_print_the_same_json(tmp_path, capsys, run):
    """--processes 2 computes the legs on two worker processes: the JSON is the serial one."""
    crane, rack = _inputs(tmp_path)
    assert main(_args(crane, rack, "--json", "--quiet", "--processes", "2")) == 0
    data = json.loads(capsys.readouterr().out)
    _, _, serial, _ = run
    assert data["strategies"] == serial["strategies"]


@pytest.mark.parametrize(
    ("more", "needle"),
    [
        (("--strategies", "zv,warp"), "--strategies"),
        (("--cycles", "single,triple"), "--cycles"),
        (("--format", "gif"), "--format"),
        (("--seed", "-1"), "--seed"),
        (("--level-pairs", "1"), "--level-pairs"),
        (("--max-samples", "100"), "--max-samples"),
        (("--processes", "0"), "--processes"),
        (("--fastest-samples", "3"), "--fastest-samples"),
        (("--scheduler", "no where"), "--scheduler"),
        (("--processes", "2", "--workers", "2"), "--workers"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, capsys, more, needle):
    crane, rack = _inputs(tmp_path)
    out = tmp_path / "out"
    assert main([*_args(crane, rack, "--out", str(out)), *more]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.count("\n") == 1 and needle in cap.err and "Traceback" not in cap.err
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (RACK + "[shelf]\nwidth = 1.0\n", "shelf"),
        (RACK.replace("24.0]", "50.0]"), "load range"),
        (RACK.replace("pick = 4.0", "pick = -1.0"), "pick_time"),
        ("[rack\n", "TOML"),
    ],
)
def test_bad_rack_exits_2_naming_the_problem(tmp_path, capsys, text, needle):
    crane, rack = _inputs(tmp_path)
    rack.write_text(text, encoding="utf-8")
    assert main(_args(crane, rack, "--quiet")) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and needle in cap.err


def test_missing_rack_and_out_that_is_a_file(tmp_path, capsys):
    crane, rack = _inputs(tmp_path)
    assert main(_args(crane, tmp_path / "none.toml")) == 2
    assert "no such file" in capsys.readouterr().err
    blocker = tmp_path / "blocker"
    blocker.write_text("x", encoding="utf-8")
    assert main(_args(crane, rack, "--out", str(blocker))) == 2
    assert "not a folder" in capsys.readouterr().err
    assert blocker.read_text(encoding="utf-8") == "x"


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_no_half_written_files(tmp_path, capsys, monkeypatch, error):
    """A failure while writing the NetCDF (after the CSVs) leaves no file and no folder."""
    import stackercrane.output.report.cycles as cycles_mod

    crane, rack = _inputs(tmp_path)
    out = tmp_path / "out"

    def broken(ds, path):
        Path(path).write_bytes(b"half")
        raise error("disk gone")

    monkeypatch.setattr(cycles_mod, "write_netcdf", broken)
    args = _args(crane, rack, "--out", str(out), "--cycles", "single", "--format", "none")
    if error is KeyboardInterrupt:
        assert main([*args, "--quiet"]) == 130
    else:
        with pytest.raises(RuntimeError):
            main([*args, "--quiet"])
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crane.toml", "rack.toml"]
    capsys.readouterr()


def test_existing_out_keeps_its_files_when_a_run_fails(tmp_path, capsys, monkeypatch):
    import stackercrane.output.report.cycles as cycles_mod

    crane, rack = _inputs(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "cycles_zv.csv").write_text("old\n", encoding="utf-8")

    def broken(ds, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(cycles_mod, "write_netcdf", broken)
    args = _args(crane, rack, "--out", str(out), "--cycles", "single", "--format", "none")
    assert main([*args, "--quiet"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert [p.name for p in out.iterdir()] == ["cycles_zv.csv"]
    assert (out / "cycles_zv.csv").read_text(encoding="utf-8") == "old\n"


def test_report_with_a_bad_rack_exits_2(tmp_path, capsys):
    crane, rack = _inputs(tmp_path)
    rack.write_text(RACK + "[shelf]\n", encoding="utf-8")
    code = main(
        ["report", "--config", str(crane), "--rack", str(rack), "--out", str(tmp_path / "r")]
    )
    assert code == 2
    cap = capsys.readouterr()
    assert cap.err.count("\n") == 1 and "shelf" in cap.err
    assert not (tmp_path / "r").exists()


def test_report_backend_options_need_a_rack(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", "--processes", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--rack" in err and "Traceback" not in err
    assert not out.exists()
