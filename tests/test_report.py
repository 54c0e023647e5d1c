"""``generate_report`` and ``stackercrane report``: files, contents, atomicity, errors."""

from __future__ import annotations

import csv
import html
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.linalg import eigh
from scipy.signal import lsim

from stackercrane import Crane, ParameterError
from stackercrane.cli import main
from stackercrane.output.report import (
    Report,
    csv_text,
    generate_report,
    load_position_sweep,
)

from reference.physical import physical_state_space

ELEMENTS = (1, 3, 6)  # a coarse crane (N_d = 12): quick, and eigh is exact enough on it

OUTPUTS = ("inclination_45", "inclination_30", "inclination_15", "position", "velocity")

SIM_COLUMNS = [
    "time",
    "force",
    "position",
    "velocity",
    "acceleration",
    "inclination_45",
    "inclination_30",
    "inclination_15",
]

#: every figure of the report (stem) with the CSV files behind it and their headers
EXPECTED = {
    "fig3_damping_ratio": {
        "fig3_damping_ratio.csv": ["frequency_hz", "damping_ratio", "mass_term", "stiffness_term"],
        "modes.csv": [
            "mode",
            "frequency_hz",
            "omega_rad_s",
            "period_s",
            "damping_ratio",
            "modal_damping_1_s",
        ],
    },
    "fig5_case1": {"fig5_case1.csv": SIM_COLUMNS},
    "fig6_case2": {"fig6_case2.csv": SIM_COLUMNS},
    "fig7_case3": {
        "fig7_case3.csv": [
            "time",
            "force",
            *(
                f"{c}_load_{h}"
                for h in ("1", "11.75", "22.5", "33.25", "44")
                for c in ("position", "velocity", "acceleration", "inclination_45")
            ),
        ]
    },
    "mode_shapes": {
        "mode_shapes.csv": ["height_m", "mode_1", "mode_2", "mode_3", "mode_4"],
    },
    "fig4a_bode_tip_inclination": {
        "fig4a_bode_tip_inclination.csv": [
            "frequency_hz",
            "inclination_45_magnitude",
            "inclination_45_magnitude_db",
            "inclination_45_phase_deg",
        ],
        "fig4_frequency_response.csv": [
            "frequency_hz",
            *(f"{o}_{q}" for o in OUTPUTS for q in ("magnitude", "phase_deg")),
        ],
    },
    "fig4b_bode_position": {
        "fig4b_bode_position.csv": [
            "frequency_hz",
            "position_magnitude",
            "position_magnitude_db",
            "position_phase_deg",
        ],
    },
    "frequencies_vs_load_position": {
        "frequencies_vs_load_position.csv": [
            "load_position_m",
            "f1_hz",
            "f2_hz",
            "f3_hz",
            "f4_hz",
        ],
    },
    "gravity_frequencies": {
        "gravity_frequencies.csv": [
            "load_position_m",
            *(f"f{j}_hz" for j in range(1, 5)),
            *(f"f{j}_gravity_hz" for j in range(1, 5)),
            *(f"f{j}_change_percent" for j in range(1, 5)),
            "held_f1_hz",
            "held_f1_gravity_hz",
            "held_f1_change_percent",
        ],
        "buckling_factor.csv": ["load_position_m", "buckling_factor"],
    },
    "travel_strategies": {
        "travel_strategies.csv": [
            "load_position_m",
            "held_f1_hz",
            *(
                f"{s}_{q}"
                for s in ("unshaped", "zv", "zvd", "ei", "robust")
                for q in ("move_time_s", "settling_time_s", "residual_sway_m", "peak_sway_m")
            ),
        ],
    },
    "shaper_sensitivity": {
        "shaper_sensitivity.csv": [
            "frequency_hz",
            *(f"{s}_residual_ratio" for s in ("zv", "zvd", "ei", "robust")),
        ],
    },
    "shaped_move": {
        "shaped_move.csv": [
            "time",
            *(
                f"{s}_{q}"
                for s in ("unshaped", "zv")
                for q in ("position", "velocity", "acceleration", "tip_sway")
            ),
        ],
    },
}


@pytest.fixture(scope="module")
def crane() -> Crane:
    return Crane(name="coarse test crane").with_elements(ELEMENTS)


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory, crane):
    out = tmp_path_factory.mktemp("report")
    calls = []
    report = generate_report(
        crane,
        out,
        formats=("png", "svg"),
        progress=lambda i, n, label: calls.append((i, n, label)),
        sweep_points=6,
        frequency_points=60,
        time_step=0.02,
        dpi=40,  # the tests read the CSV data and the file types, not the raster's detail
    )
    return out, report, calls


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def _reference_omega(crane: Crane, load_position: float | None = None) -> np.ndarray:
    """Natural frequencies (rad/s) by a dense eigh on the model's M and S."""
    model = crane.model(load_position=load_position)
    lam = eigh(model.stiffness_matrix, model.mass_matrix, eigvals_only=True)
    return np.sqrt(np.abs(lam))


def test_every_figure_and_csv_is_written(report_dir):
    out, report, _ = report_dir
    assert isinstance(report, Report)
    for stem, data in EXPECTED.items():
        for fmt in ("png", "svg"):
            assert (out / f"{stem}.{fmt}").stat().st_size > 0
        for name, header in data.items():
            path = out / name
            assert path.stat().st_size > 0
            got, values = _read_csv(path)
            assert got == header, name
            assert values.shape[1] == len(header) and values.shape[0] >= 2
    assert (out / "index.html").stat().st_size > 0
    assert Crane.from_toml(out / "crane.toml") == report.crane
    assert set(report.files) == set(out.iterdir())
    assert report.files[-1] == out / "index.html"


def test_png_is_a_png(report_dir):
    out, _, _ = report_dir
    for stem in EXPECTED:
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_index_references_every_figure_and_the_parameters(report_dir, crane):
    out, report, _ = report_dir
    text = (out / "index.html").read_text(encoding="utf-8")
    for stem, data in EXPECTED.items():
        assert f'<img src="{stem}.png"' in text
        assert f'href="{stem}.svg"' in text
        for name in data:
            assert f'href="{name}"' in text
    # the page links to exactly the files that exist (relative links), and nothing else
    refs = set(re.findall(r'(?:src|href)="([^"#]+)"', text))
    assert refs == {p.name for p in out.iterdir()} - {"index.html"}
    assert crane.name in text
    assert "S_b" in text and "N·m/rad" in text
    assert len(report.sections) == len(EXPECTED)
    for sec in report.sections:
        assert sec.caption and sec.caption in html.unescape(text)


def test_progress_is_reported_in_order(report_dir):
    _, _, calls = report_dir
    total = calls[0][1]
    assert [c[0] for c in calls] == list(range(1, total + 1))
    assert all(c[1] == total for c in calls)
    assert total >= 4
    assert all(isinstance(c[2], str) and c[2] for c in calls)
    assert calls[-1][2] == "index page"
    assert any("Bode" in c[2] for c in calls)


def test_modes_csv_matches_an_independent_eigensolution(report_dir, crane):
    out, _, _ = report_dir
    _, values = _read_csv(out / "modes.csv")
    omega = _reference_omega(crane)[1:]  # flexible modes only: the rigid mode has no period
    assert np.all(np.isfinite(values))
    np.testing.assert_array_equal(values[:, 0], np.arange(1, crane.model().dof))
    np.testing.assert_allclose(values[:, 2], omega, rtol=1e-7)
    np.testing.assert_allclose(values[:, 1], omega / (2 * np.pi), rtol=1e-7)
    np.testing.assert_allclose(values[:, 3], 2 * np.pi / omega, rtol=1e-7)
    # damping: (a, b) from the two specification pairs by hand (equation 21); the
    # proportional part a + b α² of the modal damping, and ζ from the complex
    # eigenvalues of the assembled M q̈ + D q̇ + S q = 0 with D = Tᵀ (a M_m + b S_m) T
    w = 2 * np.pi * np.array([0.5, 2.5])
    a, b = np.linalg.solve(np.column_stack((np.ones(2), w**2)), 2 * 0.02 * w)
    np.testing.assert_allclose(values[:, 5], a + b * omega**2, rtol=1e-6)
    model = crane.model()
    M, S, n = model.mass_matrix, model.stiffness_matrix, model.dof
    T = np.hstack((-np.ones((n - 1, 1)), np.eye(n - 1)))
    D = T.T @ (a * M[1:, 1:] + b * S[1:, 1:]) @ T
    Minv = np.linalg.inv(M)
    lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ S, -Minv @ D]]))
    # the rigid mode's double root at 0 splits by rounding (about sqrt(eps ‖M⁻¹S‖)):
    # keep the flexible roots, far from it
    lam = lam[(lam.imag > 0.0) & (np.abs(lam) > 1e-3 * omega[0])]
    lam = lam[np.argsort(np.abs(lam))][:5]
    np.testing.assert_allclose(values[:5, 4], -lam.real / np.abs(lam), rtol=1e-4)


def test_damping_csv_follows_equation_22(report_dir):
    out, _, _ = report_dir
    _, v = _read_csv(out / "fig3_damping_ratio.csv")
    w = 2 * np.pi * v[:, 0]
    wp = 2 * np.pi * np.array([0.5, 2.5])
    a, b = np.linalg.solve(np.column_stack((np.ones(2), wp**2)), 2 * 0.02 * wp)
    np.testing.assert_allclose(v[:, 2], a / (2 * w), rtol=1e-9)
    np.testing.assert_allclose(v[:, 3], b * w / 2, rtol=1e-9)
    np.testing.assert_allclose(v[:, 1], v[:, 2] + v[:, 3], rtol=1e-9)
    assert v[0, 0] <= 0.05 and v[-1, 0] >= 30.0


def test_mode_shapes_csv(report_dir, crane):
    out, _, _ = report_dir
    _, v = _read_csv(out / "mode_shapes.csv")
    z = v[:, 0]
    assert z[0] == 0.0 and z[-1] == pytest.approx(crane.height)
    np.testing.assert_allclose(np.max(np.abs(v[:, 1:]), axis=0), 1.0, rtol=1e-9)
    # a mode's shape solves (S - α² M) ψ = 0: read it back at the node heights
    model = crane.model()
    omega = _reference_omega(crane)
    nodes = model.node_heights
    for j in range(1, 5):
        psi = np.interp(nodes, z, v[:, j])  # piecewise linear along rigid elements
        res = model.stiffness_matrix @ psi - omega[j] ** 2 * model.mass_matrix @ psi
        scale = np.linalg.norm(model.stiffness_matrix @ psi)
        assert np.linalg.norm(res) < 1e-6 * scale


def test_sweep_csv_matches_eigh_at_every_position(report_dir, crane):
    out, _, _ = report_dir
    _, v = _read_csv(out / "frequencies_vs_load_position.csv")
    lo, hi = crane.lifting_carriage.position_range
    np.testing.assert_allclose(v[:, 0], np.linspace(lo, hi, 6))
    for row in v:
        ref = _reference_omega(crane, row[0])[1:5] / (2 * np.pi)
        np.testing.assert_allclose(row[1:], ref, rtol=1e-7)


def _direct_response(crane: Crane, f: np.ndarray) -> np.ndarray:
    """H(j 2π f) by solving (S - ω² M + jω D) q = F at each frequency (equation 17).

    Rows: inclinations at 45, 30, 15 m, crane position, velocity (m/N, m/(s·N)).
    """
    model = crane.model()
    M, S, D = model.mass_matrix, model.stiffness_matrix, model.damping_matrix()
    F = model.force_vector()
    L = np.vstack((model.inclination_operator([45.0, 30.0, 15.0]), np.eye(model.dof)[:1]))
    out = []
    for w in 2 * np.pi * f:
        q = np.linalg.solve(S - w**2 * M + 1j * w * D, F)
        y = L @ q
        out.append(np.append(y, 1j * w * y[-1]))
    return np.array(out).T


def test_bode_csvs_match_a_direct_solution(report_dir, crane):
    out, _, _ = report_dir
    header, v = _read_csv(out / "fig4_frequency_response.csv")
    f = v[:, 0]
    assert f[0] == pytest.approx(0.05) and f[-1] == pytest.approx(30.0)
    H = _direct_response(crane, f)
    for k, name in enumerate(OUTPUTS):
        mag = v[:, header.index(f"{name}_magnitude")]
        phase = np.radians(v[:, header.index(f"{name}_phase_deg")])
        np.testing.assert_allclose(mag * np.exp(1j * phase), H[k], rtol=1e-6, atol=0)
    _, a = _read_csv(out / "fig4a_bode_tip_inclination.csv")
    np.testing.assert_allclose(a[:, 1], np.abs(H[0]), rtol=1e-6)
    np.testing.assert_allclose(a[:, 2], 20 * np.log10(np.abs(H[0])), rtol=1e-6)
    _, b = _read_csv(out / "fig4b_bode_position.csv")
    np.testing.assert_allclose(b[:, 1], np.abs(H[3]), rtol=1e-6)


def _lsim_reference(crane: Crane, load_position: float, t: np.ndarray, force: np.ndarray):
    """Position, velocity and inclinations (45, 30, 15 m) by scipy's lsim on M, D, S (eq. 17).

    The force is linear between samples (lsim's default), as in the library.
    """
    model = crane.model(load_position=load_position)
    A, B, C, _ = physical_state_space(model, exact_null_space=False)
    _, y, _ = lsim((A, B, C, np.zeros((5, 1))), force, t)
    return y.T


@pytest.mark.parametrize("stem", ["fig5_case1", "fig6_case2"])
def test_case_csv_matches_lsim(report_dir, crane, stem):
    out, _, _ = report_dir
    header, v = _read_csv(out / f"{stem}.csv")
    t, force = v[:, 0], v[:, 1]
    np.testing.assert_allclose(np.diff(t), 0.02, rtol=1e-9)
    assert np.max(np.abs(force)) == pytest.approx(2.0 * crane.total_mass)  # m_total · 2 m/s²
    ref = _lsim_reference(crane, 44.0, t, force)
    # the reference's S has S·1 of rounding size, a spurious spring eps ‖M⁻¹S‖ on the
    # travel: its error grows as eps ‖M⁻¹S‖ t² / 2 of the peak over the run
    model = crane.model(load_position=44.0)
    stiff = np.linalg.norm(np.linalg.solve(model.mass_matrix, model.stiffness_matrix), 2)
    tol = max(1e-7, np.finfo(float).eps * stiff * t[-1] ** 2 / 2)
    for k, name in enumerate(
        ("position", "velocity", "inclination_45", "inclination_30", "inclination_15")
    ):
        got = v[:, header.index(name)]
        np.testing.assert_allclose(got, ref[k], atol=tol * np.max(np.abs(ref[k])))


def test_case3_csv_matches_lsim_at_every_load_position(report_dir, crane):
    out, _, _ = report_dir
    header, v = _read_csv(out / "fig7_case3.csv")
    t, force = v[:, 0], v[:, 1]
    labels = ("1", "11.75", "22.5", "33.25", "44")
    for h, label in zip(np.linspace(1.0, 44.0, 5), labels, strict=True):
        ref = _lsim_reference(crane, h, t, force)
        got = v[:, header.index(f"inclination_45_load_{label}")]
        np.testing.assert_allclose(got, ref[2], atol=1e-7 * np.max(np.abs(ref[2])))


def test_load_position_sweep_validates(crane):
    with pytest.raises(ParameterError, match="positions"):
        load_position_sweep(crane, [0.5, 10.0])
    with pytest.raises(ParameterError, match="flexible"):
        load_position_sweep(crane, [10.0], flexible=0)
    with pytest.raises(ParameterError, match="flexible"):
        load_position_sweep(crane, [10.0], flexible=12)
    sweep = load_position_sweep(crane, [10.0, 20.0], flexible=2)
    assert sweep.names == ("f1_hz", "f2_hz")
    assert sweep.to_csv_text().splitlines()[0] == "load_position_m,f1_hz,f2_hz"


def test_csv_text_checks_shapes():
    text = csv_text(("x", "y"), ([1.0, 2.0], [3.0, 4.0]))
    assert text.splitlines()[0] == "x,y"
    np.testing.assert_array_equal(
        np.loadtxt(text.splitlines()[1:], delimiter=","), [[1.0, 3.0], [2.0, 4.0]]
    )
    with pytest.raises(ParameterError):
        csv_text(("x",), ([1.0], [2.0]))
    with pytest.raises(ParameterError):
        csv_text(("x", "y"), ([1.0], [2.0, 3.0]))


def test_bad_arguments(crane, tmp_path):
    with pytest.raises(ParameterError, match="formats"):
        generate_report(crane, tmp_path, formats=("gif",))
    with pytest.raises(ParameterError, match="formats"):
        generate_report(crane, tmp_path, formats=())
    with pytest.raises(ParameterError, match="crane"):
        generate_report("crane", tmp_path)
    with pytest.raises(ParameterError, match="progress"):
        generate_report(crane, tmp_path, progress="yes")
    assert list(tmp_path.iterdir()) == []


def test_rerun_replaces_files_whole_and_a_failure_leaves_no_partial_file(
    crane, report_dir, tmp_path, monkeypatch
):
    # coarse steps and rasters: the claim is about replacing files, not their detail
    options = {"sweep_points": 3, "frequency_points": 30, "time_step": 0.05, "dpi": 40}
    shutil.copytree(report_dir[0], tmp_path, dirs_exist_ok=True)  # an earlier report
    stale = tmp_path / "modes.csv"
    stale.write_text("garbage\n", encoding="utf-8")
    (tmp_path / "mode_shapes.png").write_bytes(b"not a png")
    generate_report(crane, tmp_path, **options)
    assert stale.read_text(encoding="utf-8").startswith("mode,frequency_hz")
    assert (tmp_path / "mode_shapes.png").read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

    # a third run fails while writing its second figure
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    original = Figure.savefig
    calls = {"n": 0}

    def failing_savefig(self, fname, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:  # half-written, then an error
            Path(fname).write_bytes(b"\x89PNG half")
            raise RuntimeError("disk full")
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", failing_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        generate_report(crane.with_load_position(20.0), tmp_path, **options)
    # the report is replaced as a whole or not at all: every file is the previous run's
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert not [p for p in tmp_path.parent.iterdir() if ".sc-" in p.name]


# ----------------------------------------------------------------------- CLI
def test_cli_report(tmp_path, capsys, report_dir):
    cfg = tmp_path / "crane.toml"
    cfg.write_text(Crane().with_elements(ELEMENTS).to_toml(), encoding="utf-8")
    out = tmp_path / "rep"
    status = main(["report", "--config", str(cfg), "--out", str(out), "--format", "pdf"])
    captured = capsys.readouterr()
    assert status == 0
    lines = captured.err.splitlines()
    assert lines and all(re.match(r"^\[\d+/\d+\] \S", x) for x in lines)
    assert str(out / "index.html") in captured.out
    for stem in EXPECTED:
        assert (out / f"{stem}.pdf").read_bytes()[:4] == b"%PDF"
        assert not (out / f"{stem}.png").exists()
    assert f'href="{stem}.pdf"' in (out / "index.html").read_text(encoding="utf-8")
    total = report_dir[2][0][1]  # the steps of a report (progress of the shared run)
    assert len(lines) == total and lines[-1].endswith("index page")


@pytest.mark.parametrize(
    "content",
    [None, "this is = not toml [", "[mast]\nbogus_key = 1\n", "[bottom_frame]\nmass = -3.0\n"],
)
def test_cli_bad_config_is_one_line_and_status_2(tmp_path, capsys, content):
    cfg = tmp_path / "bad.toml"
    if content is not None:
        cfg.write_text(content, encoding="utf-8")
    status = main(["report", "--config", str(cfg), "--out", str(tmp_path / "rep")])
    captured = capsys.readouterr()
    assert status == 2
    assert len(captured.err.strip().splitlines()) == 1
    assert "Traceback" not in captured.err
    assert not (tmp_path / "rep").exists()


def test_cli_bad_format(tmp_path, capsys):
    status = main(["report", "--out", str(tmp_path / "rep"), "--format", "png,gif"])
    captured = capsys.readouterr()
    assert status == 2
    assert len(captured.err.strip().splitlines()) == 1
    assert "--format" in captured.err


# ------------------------------------------------------- simulation figures (Figures 5-7)
def test_time_response_figure_panels_and_units():
    from stackercrane.output.plotting.simulation import plot_time_response

    t = np.linspace(0.0, 4.0, 81)
    force = np.where(t < 1.0, 2000.0, 0.0)  # N
    x, v = 0.1 * t**2, 0.2 * t
    z = np.vstack((1e-3 * np.sin(t), 5e-4 * np.sin(t)))  # m
    fig = plot_time_response(t, force, x, v, z, ["L1: 45 m", "L2: 30 m"], title="case")
    axes = fig.axes
    assert len(axes) == 4
    units = [ax.get_ylabel() for ax in axes]
    assert "(kN)" in units[0] and "(m)" in units[1] and "(m/s)" in units[2]
    assert "(mm)" in units[3]
    assert "(s)" in axes[3].get_xlabel()
    np.testing.assert_allclose(axes[0].get_lines()[0].get_ydata(), force / 1e3)
    curves = [line for line in axes[3].get_lines() if line.get_label().startswith("L")]
    np.testing.assert_allclose(curves[0].get_ydata(), 1e3 * z[0])
    assert [t.get_text() for t in axes[3].get_legend().get_texts()] == ["L1: 45 m", "L2: 30 m"]


def test_time_response_figure_several_runs_and_bad_input():
    from stackercrane.output.plotting.simulation import plot_time_response

    t = np.linspace(0.0, 1.0, 11)
    x = np.vstack((t, 2 * t))
    z = np.vstack((t, t))
    fig = plot_time_response(t, t, x, x, z, ["a", "b"], run_labels=["h1", "h2"])
    assert [t.get_text() for t in fig.axes[1].get_legend().get_texts()] == ["h1", "h2"]
    with pytest.raises(ParameterError, match="run_labels"):
        plot_time_response(t, t, x, x, z, ["a", "b"])
    with pytest.raises(ParameterError, match="labels"):
        plot_time_response(t, t, t, t, z, ["a"])
    with pytest.raises(ParameterError, match="position"):
        plot_time_response(t, t, t[:5], t, z, ["a", "b"])
