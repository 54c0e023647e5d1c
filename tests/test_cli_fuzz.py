"""Fuzzing the command line: bad input never crashes, results are never non-finite.

Every case runs ``stackercrane.cli.main`` in-process on a coarse crane, in a
fresh working folder, under an alarm that fails the test if it hangs.  The
contract checked (see the ``--help`` epilog):

* exit status 0, 2 or 3 -- never an exception or any other status;
* on 2 and 3 exactly one line on stderr, no traceback, nothing on stdout,
  and no file or folder left that the run created;
* on 0 JSON on stdout is strict JSON (no NaN or Infinity), no ``inf`` or
  ``nan`` in the text, and every CSV file written holds only finite numbers.

Every command except ``calibrate``, ``sweep`` and ``plot-sweep`` (fuzzed in
their own tests) is covered: ``modes``, ``bode``, ``simulate``, ``report``,
``move``, ``shapers`` and ``family``.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
import signal
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stackercrane import Crane
from stackercrane.cli import main
from stackercrane.crane.parameters import DampingSpec

#: seconds any one command may take before it counts as a hang
HANG_SECONDS = 60

#: appended last, so that they win over fuzzed values: keep every case small
BOUNDS = {
    "modes": ["--max-dof", "60"],
    "bode": ["--max-dof", "60", "--max-frequencies", "400"],
    "simulate": ["--max-dof", "60", "--max-samples", "20000"],
    "report": ["--max-dof", "60"],
    "move": ["--max-dof", "60", "--max-samples", "20000"],
    "shapers": ["--max-dof", "60"],
    "family": ["--max-dof", "60"],
}

#: files every case starts with (a failed run must leave exactly these)
FIXTURES = {"folder", "bad.csv", "ok.csv", "bad.toml", "undamped.toml"}

#: an admissible crane without damping: its sway never settles
UNDAMPED = Crane(damping=DampingSpec(pairs=None, a=0.0, b=0.0)).to_toml()

FLAGS = {
    "modes": ["--config", "--load-position", "--elements", "--count", "--json"],
    "bode": [
        "--config",
        "--load-position",
        "--elements",
        "--heights",
        "--out",
        "--fmin",
        "--fmax",
        "--points",
    ],
    "simulate": [
        "--config",
        "--load-position",
        "--elements",
        "--case",
        "--force",
        "--duration",
        "--dt",
        "--heights",
        "--out",
    ],
    "move": [
        "--config",
        "--load-position",
        "--distance",
        "--v-max",
        "--a-max",
        "--j-max",
        "--shaper",
        "--tolerance",
        "--heights",
        "--hoist-from",
        "--hoist-to",
        "--hoist-v-max",
        "--hoist-a-max",
        "--hoist-j-max",
        "--shaper-schedule",
        "--out",
        "--json",
    ],
    "shapers": [
        "--config",
        "--load-position",
        "--distance",
        "--v-max",
        "--a-max",
        "--j-max",
        "--tolerance",
        "--out",
    ],
    "family": [
        "--config",
        "--load-positions",
        "--payloads",
        "--base",
        "--modes",
        "--heights",
        "--tolerance",
        "--out",
        "--plot",
        "--lpv",
        "--degree",
        "--adaptive",
    ],
}
SWITCHES = {"--json", "--adaptive"}

#: options whose value is a path the output may echo
_PATH_OPTIONS = {"--out", "--config", "--rack"}
#: a number that is not finite, printed in text output (a word of its own)
_NON_FINITE = re.compile(r"(?<![A-Za-z_])[-+]?(inf|nan|infinity)(?![A-Za-z_])", re.IGNORECASE)


class Hang(BaseException):
    """Raised by the alarm: a command did not finish in time."""


@contextlib.contextmanager
def alarm(seconds: int):
    def handler(signum, frame):
        raise Hang(f"no result after {seconds} s")

    old = signal.signal(signal.SIGALRM, handler)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _strict_json(text: str) -> object:
    def refuse(name: str) -> object:
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def _check_csv_finite(path: Path) -> None:
    with path.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows, path
    for row in rows[1:]:
        for cell in row:
            assert math.isfinite(float(cell)), (path, row)


def run_case(argv: list[str], capsys) -> int:
    """Run one command line in a fresh folder and check the contract; returns the status."""
    command = argv[0] if argv else ""
    full = [*argv, *BOUNDS.get(command, [])]
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as work:
        os.chdir(work)
        try:
            (Path(work) / "folder").mkdir()
            (Path(work) / "bad.csv").write_bytes(b"time,force\n0,0\n1,\xff\n")
            (Path(work) / "ok.csv").write_text("time,force\n0,0\n0.5,1000\n1,0\n")
            (Path(work) / "bad.toml").write_bytes(b"name = \xff\n")
            (Path(work) / "undamped.toml").write_text(UNDAMPED, encoding="utf-8")
            assert {p.name for p in Path(work).iterdir()} == FIXTURES
            capsys.readouterr()
            with alarm(HANG_SECONDS):
                status = main(full)
            out, err = capsys.readouterr()
            assert status in (0, 2, 3), (full, status, err)
            assert "Traceback" not in err, (full, err)
            if status != 0:
                lines = err.splitlines()
                if command == "report":  # progress lines come first
                    lines = [x for x in lines if not x.startswith("[")]
                assert len(lines) == 1, (full, err)
                assert out == "", (full, out)
                left = {str(p.relative_to(work)) for p in Path(work).rglob("*")}
                assert left == FIXTURES, (full, "left behind", left - FIXTURES)
            else:
                if "--json" in full:
                    _strict_json(out)
                else:
                    # the paths the user gave are echoed ("wrote nan/bode.csv"): not results
                    text = out
                    for i, arg in enumerate(full[:-1]):
                        if arg in _PATH_OPTIONS and full[i + 1]:
                            text = text.replace(full[i + 1], "<path>")
                    assert not _NON_FINITE.search(text), (full, out)
                for path in Path(work).rglob("*.csv"):
                    if path.is_file() and path.name not in ("bad.csv", "ok.csv"):
                        _check_csv_finite(path)
            assert not list(Path(work).rglob(".*tmp-sc*")), "temporary file left behind"
        finally:
            os.chdir(here)
    return status


# --------------------------------------------------------------- seeded corpus
HOIST = ["move", "--elements", "1,2,3", "--hoist-from", "1", "--hoist-to", "44"]
CORPUS = [
    ["modes", "--elements", "1,2,3", "--load-position", "nan"],
    ["modes", "--elements", "1,2,3", "--load-position", "inf"],
    ["modes", "--elements", "1,2,3", "--load-position", "1e308"],
    ["modes", "--elements", "1,2,3", "--count", "9" * 5000],
    ["modes", "--elements", "9" * 5000 + ",1,1"],
    ["modes", "--elements", "1,2,100000"],
    ["modes", "--elements", "-1,2,3"],
    ["modes", "--elements", ""],
    ["modes", "--elements", "1,2,3", "--config", ""],
    ["modes", "--elements", "1,2,3", "--config", "folder"],
    ["modes", "--elements", "1,2,3", "--config", "bad.toml"],
    ["modes", "--elements", "1,2,3", "--config", "/dev/zero"],
    ["modes", "--elements", "1,2,3", "--config", "missing\nfile.toml"],
    ["modes", "--elements", "1,2,3", "--json"],
    ["modes", "--elements", "1,2,3", "--json", "--count", "1"],
    ["modes", "--frobnicate\nx"],
    ["bode", "--elements", "1,2,3", "--fmax", "1e300"],
    ["bode", "--elements", "1,2,3", "--fmin", "1e-308"],
    ["bode", "--elements", "1,2,3", "--fmin", "0"],
    ["bode", "--elements", "1,2,3", "--points", "10000000"],
    ["bode", "--elements", "1,2,3", "--points", "0"],
    ["bode", "--elements", "1,2,3", "--heights", "nan"],
    ["bode", "--elements", "1,2,3", "--heights", "45,45"],
    ["bode", "--elements", "1,2,3", "--heights", ",".join(["10"] * 100000)],
    ["bode", "--elements", "1,2,3", "--out", ""],
    ["bode", "--elements", "1,2,3", "--out", "ok.csv"],
    ["bode", "--elements", "1,2,3", "--points", "20", "--out", "nan"],
    ["bode", "--elements", "1,2,3", "--points", "20", "--out", "csv:ok.csv"],
    ["bode", "--elements", "1,2,3", "--points", "20", "--out", "o"],
    ["simulate", "--elements", "1,2,3", "--duration", "1e12"],
    ["simulate", "--elements", "1,2,3", "--dt", "1e-9"],
    ["simulate", "--elements", "1,2,3", "--dt", "1e-300"],
    ["simulate", "--elements", "1,2,3", "--dt", "0"],
    ["simulate", "--elements", "1,2,3", "--out", ""],
    ["simulate", "--elements", "1,2,3", "--out", "folder"],
    ["simulate", "--elements", "1,2,3", "--out", "folder/"],
    ["simulate", "--elements", "1,2,3", "--out", "missing/x.csv"],
    ["simulate", "--elements", "1,2,3", "--force", "step:1e308", "--duration", "1"],
    ["simulate", "--elements", "1,2,3", "--force", "step:1e308", "--out", "s.csv"],
    ["simulate", "--elements", "1,2,3", "--force", "step:nan"],
    ["simulate", "--elements", "1,2,3", "--force", "step:"],
    ["simulate", "--elements", "1,2,3", "--force", "csv:bad.csv"],
    ["simulate", "--elements", "1,2,3", "--force", "csv:/dev/zero"],
    ["simulate", "--elements", "1,2,3", "--force", "csv:folder"],
    ["simulate", "--elements", "1,2,3", "--force", "csv:ok.csv", "--out", "s.csv"],
    ["simulate", "--elements", "1,2,3", "--force", "csv:ok.csv", "--dt", "1e-9"],
    ["simulate", "--elements", "1,2,3", "--case", "3", "--duration", "2", "--out", "c3.csv"],
    ["simulate", "--elements", "1,2,3", "--heights", "1e308"],
    ["simulate", "--elements", "1,2,3", "--duration", "1e308", "--dt", "1e308"],
    ["simulate", "--elements", "1,2,3", "--duration", "1e8", "--dt", "1e8"],
    ["simulate", "--elements", "1,2,3", "--out", "/dev/null"],
    ["report", "--elements", "1,2,3", "--out", "/dev/null"],
    ["modes", "--elements", "1,2,3", "--config", "a\x00b.toml"],
    ["simulate", "--elements", "1,2,3", "--out", "a\x00b.csv"],
    ["report", "--elements", "1,2,3", "--out", "a\x00b"],
    ["bode", "--elements", "1,2,3", "--points", "20", "--out", "/dev/null"],
    ["report", "--elements", "1,2,3", "--format", "gif"],
    ["report", "--elements", "1,2,3", "--out", ""],
    ["report", "--elements", "1,2,3", "--out", "ok.csv"],
    ["report", "--elements", "1,2,3", "--config", "bad.toml"],
    ["report", "--elements", "1,2,3", "--load-position", "-5"],
    # move and shapers: the travel flags within their ranges, the work bounded
    ["shapers", "--elements", "1,2,3", "--tolerance", "1e308"],
    ["shapers", "--elements", "1,2,3", "--a-max", "1e-308"],
    ["shapers", "--elements", "1,2,3", "--a-max", "1e-6"],
    ["shapers", "--elements", "1,2,3", "--distance", "1e5", "--v-max", "1e-6"],
    ["shapers", "--elements", "1,2,3", "--distance", "-5"],
    ["shapers", "--elements", "1,2,3", "--out", ""],
    ["shapers", "--elements", "1,2,3", "--out", "ok.csv"],
    ["shapers", "--elements", "1,2,3", "--out", "/proc/sc-fuzz"],
    ["move", "--elements", "1,2,3", "--distance", "1e308", "--json"],
    ["move", "--elements", "1,2,3", "--distance", "1e5", "--json"],
    ["move", "--elements", "1,2,3", "--distance", "1e5", "--v-max", "1e-6", "--json"],
    ["move", "--elements", "1,2,3", "--distance", "-3", "--shaper", "optimal"],
    ["move", "--elements", "1,2,3", "--j-max", "5e-324"],
    ["move", "--elements", "1,2,3", "--tolerance", "0"],
    ["move", "--config", "undamped.toml", "--elements", "1,2,3", "--json"],
    ["move", "--config", "undamped.toml", "--elements", "1,2,3", "--out", "u.csv"],
    ["move", "--config", "undamped.toml", "--elements", "1,2,3", "--shaper", "zvd"],
    [*HOIST, "--hoist-j-max", "1e-12"],
    [*HOIST, "--hoist-j-max", "1e-6"],
    [*HOIST, "--hoist-v-max", "1e-2"],
    ["move", "--elements", "1,2,3", "--hoist-from", "44", "--hoist-to", "1", "--shaper", "zv"],
    ["move", "--elements", "1,2,3", "--hoist-from", "1", "--hoist-to", "1e308"],
    ["move", "--elements", "1,2,3", "--hoist-from", "1"],
    ["move", "--elements", "1,2,3", "--hoist-v-max", "1"],
    ["move", "--elements", "1,2,3", "--shaper-schedule", "end"],
    ["move", "--elements", "1,2,3", "--out", "/dev/null", "--json"],
    ["move", "--elements", "1,2,3", "--out", "/proc/sc-fuzz.csv"],
    ["move", "--elements", "1,2,3", "--out", "folder"],
    # family: ranges, grids and output targets
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--plot", "/proc/F.png"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--lpv", "/proc/L.nc"],
    ["family", "--elements", "1,2,3", "--out", "/proc/F.nc"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--plot", "F.nc"],
    ["family", "--elements", "1,2,3", "--out", "F.png"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--plot", "F.gif"],
    ["family", "--elements", "1,2,3", "--out", "/dev/null"],
    ["family", "--elements", "1,2,3", "--out", "/dev/null", "--plot", "/dev/null"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--load-positions", "44:1:5"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--load-positions", "1:44:" + "9" * 30],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--load-positions", "1:44:1e3"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--load-positions", "1:nan:3"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--load-positions", "99,100"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--payloads", "-1"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--payloads", "1e308"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--modes", "1000"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--tolerance", "1"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--tolerance", "5e-324"],
    ["family", "--elements", "1,2,3", "--out", "F.nc", "--lpv", "L.nc", "--degree", "99"],
    ["family", "--elements", "1,2,3", "--out", "", "--plot", "x.png"],
    ["family", "--elements", "1,2,3", "--out", "folder"],
    ["family", "--elements", "1,2,3", "--out", "missing/F.nc"],
    [],
    ["frobnicate"],
]


@pytest.mark.parametrize("argv", CORPUS, ids=[" ".join(a)[:60] for a in CORPUS])
def test_corpus_of_bad_command_lines(argv, capsys):
    run_case(argv, capsys)


def test_known_refusals_have_the_documented_status(capsys):
    cases = {
        ("bode", "--elements", "1,2,3", "--fmax", "1e300"): 2,
        ("bode", "--elements", "1,2,3", "--points", "10000000"): 2,
        ("simulate", "--elements", "1,2,3", "--duration", "1e12"): 2,
        ("simulate", "--elements", "1,2,3", "--force", "step:1e308", "--out", "s.csv"): 3,
        ("modes", "--elements", "1,2,3", "--json"): 0,
        ("shapers", "--elements", "1,2,3", "--tolerance", "1e308"): 2,
        ("shapers", "--elements", "1,2,3", "--a-max", "1e-308"): 2,
        ("move", "--elements", "1,2,3", "--distance", "1e308", "--json"): 2,
        ("move", "--hoist-from", "1", "--hoist-to", "44", "--hoist-j-max", "1e-12"): 2,
        ("move", "--elements", "1,2,3", "--out", "/dev/null", "--json"): 0,
        ("family", "--elements", "1,2,3", "--out", "F.nc", "--plot", "/proc/F.png"): 2,
    }
    for argv, expected in cases.items():
        assert run_case(list(argv), capsys) == expected, argv


def test_an_undamped_crane_never_settles_and_says_so(tmp_path, capsys):
    path = tmp_path / "undamped.toml"
    path.write_text(UNDAMPED, encoding="utf-8")
    argv = ["move", "--config", str(path), "--elements", "1,2,3"]
    assert main([*argv, "--json"]) == 0
    data = _strict_json(capsys.readouterr().out)
    assert data["settling_time_s"] is None  # never: not a number, so not Infinity
    assert min(data["residual_sway_m"].values()) > 0.005
    assert main(argv) == 0
    assert "settling time (5 mm) never," in capsys.readouterr().out


def test_bounds_say_how_to_raise_them(capsys):
    assert main(["bode", "--elements", "1,2,3", "--points", "10000000"]) == 2
    assert "--max-frequencies" in capsys.readouterr().err
    assert main(["simulate", "--elements", "1,2,3", "--dt", "1e-9"]) == 2
    assert "--max-samples" in capsys.readouterr().err
    assert main(["modes", "--elements", "1,2,5000"]) == 2
    assert "--max-dof" in capsys.readouterr().err


# -------------------------------------------------------------------- hypothesis
EXTREME = [
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "3",
    "0.5",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "",
    " ",
    "1,2,3",
    "1,2",
    "45,30,15",
    "step:1000",
    "step:1e308",
    "csv:ok.csv",
    "csv:bad.csv",
    "csv:missing.csv",
    "csv:folder",
    "folder",
    "bad.toml",
    "undamped.toml",
    "missing.toml",
    "out.csv",
    "sub/out.csv",
    "ünïcødé",
    "\u202e\u0000x",
    "9" * 400,
    "1e5",
    "-1e5",
    "1e-6",
    "1e-9",
    "1e3",
    "1e4",
    "1e6",
    "44",
    "22.5",
    "1:44:3",
    "44:1:3",
    "1:44:1",
    "none",
    "zv",
    "optimal",
    "end",
    "held",
    "F.nc",
    "F.png",
    "/dev/null",
    "/proc/sc-fuzz.png",
    "missing/F.nc",
]
values = st.one_of(
    st.sampled_from(EXTREME),
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)


def command_lines(command: str) -> st.SearchStrategy[list[str]]:
    """Random command lines of ``command`` on a coarse crane: its flags, extreme values."""
    argv = [command, "--elements", "1,2,3"]
    if command == "bode":
        argv += ["--points", "20"]
    if command == "simulate":
        argv += ["--duration", "2"]
    if command == "family":
        argv += ["--load-positions", "1:44:3", "--out", "F.nc"]

    def with_values(flags: list[str]) -> st.SearchStrategy[list[str]]:
        parts = [st.just([f]) if f in SWITCHES else st.tuples(st.just(f), values) for f in flags]
        return st.tuples(*parts).map(lambda ps: [*argv, *(x for p in ps for x in p)])

    return st.lists(st.sampled_from(FLAGS[command]), max_size=4).flatmap(with_values)


#: examples per command (a few tens of seconds in all); raise for a longer local run
EXAMPLES = int(os.environ.get("STACKERCRANE_FUZZ_EXAMPLES", "6"))


@pytest.mark.parametrize("command", sorted(FLAGS))
def test_fuzzed_command_lines_keep_the_contract(command, capsys):
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(argv=command_lines(command))
    def check(argv):
        run_case(argv, capsys)

    check()
