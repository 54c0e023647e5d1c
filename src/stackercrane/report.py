"""Reports that regenerate every analysis of Hajdu & Gáspár for a given crane.

:func:`generate_report` writes, into one folder, a figure (PNG, and SVG/PDF on
request) and the CSV data behind it for each analysis, the crane's TOML, and
last an ``index.html`` that shows the figures with captions and the crane's
parameters.  Every file is written atomically (see :mod:`stackercrane.files`):
re-running into the same folder replaces files whole, and an interrupted run
leaves no half-written file.

Analyses
--------
* Figure 3: damping ratio against natural frequency for the Rayleigh
  coefficients (equation 22), the model's flexible modes marked;
* mode shapes of the first flexible modes along the mast (equation 15);
* first natural frequencies against the lifted-load position;
* Figure 4(a)/(b): Bode diagrams of the transfer functions (equation 23) from
  the tractive force to the mast-tip inclination and to the crane position;
* Figures 5-7: the paper's three simulation cases.
"""

from __future__ import annotations

import html
import io
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import FIGURE_FORMATS, atomic_write_text
from .modal import Modes
from .parameters import Crane
from .validation import ParameterError, check_integer, check_positive, check_real_array

__all__ = [
    "FORMATS",
    "LoadPositionSweep",
    "ProgressCallback",
    "Report",
    "ReportSection",
    "csv_text",
    "generate_report",
    "load_position_sweep",
    "paper_heights",
]

#: figure formats :func:`generate_report` can write
FORMATS = FIGURE_FORMATS

_A = "\u03b1"  # Greek alpha (natural frequency), kept out of the source for the linter
_DASH = "\u2013"  # en dash, for ranges

#: ``progress(step, total, label)``: called before each step (1-based)
ProgressCallback = Callable[[int, int, str], None]


def csv_text(header: Sequence[str], columns: Sequence[object]) -> str:
    """CSV text with one header line and one column per array.

    Parameters
    ----------
    header : sequence of str
        Column names (with units, e.g. ``frequency_hz``).
    columns : sequence of array_like, each shape (k,)
        The column values; written with 12 significant digits.

    Returns
    -------
    str
    """
    cols = [np.asarray(c, dtype=np.float64).ravel() for c in columns]
    if len(cols) != len(header):
        raise ParameterError("header", f"needs one name per column ({len(cols)})", list(header))
    if len({c.size for c in cols}) > 1:
        raise ParameterError("columns", "must all have the same length")
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, np.column_stack(cols), delimiter=",", fmt="%.12g")
    return buf.getvalue()


# ------------------------------------------------------------ load-position sweep
@dataclass(frozen=True, eq=False)
class LoadPositionSweep:
    """The first flexible natural frequencies over a range of lifted-load positions.

    Attributes
    ----------
    positions : ndarray, shape (k,)
        Lifted-load positions h_h in m.
    frequencies_hz : ndarray, shape (k, m)
        Natural frequency of flexible mode j (column j) at each position, in Hz.
    names : tuple of str
        Column names ``f1_hz``, ``f2_hz``, ...
    """

    positions: np.ndarray
    frequencies_hz: np.ndarray
    names: tuple[str, ...]

    def to_csv_text(self) -> str:
        """CSV text: ``load_position_m`` then one column per mode (Hz)."""
        return csv_text(("load_position_m", *self.names), (self.positions, *self.frequencies_hz.T))

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_csv_text` to ``path`` atomically."""
        return atomic_write_text(path, self.to_csv_text())


def load_position_sweep(
    crane: Crane, positions: object = None, flexible: int = 4
) -> LoadPositionSweep:
    """Natural frequencies of the first flexible modes against the lifted-load position.

    A model is built and analysed (section 3) at every position.

    Parameters
    ----------
    crane : Crane
        The crane; its element counts are used.
    positions : array_like, optional
        Lifted-load positions in m, each within the carriage's ``position_range``
        (default: 45 evenly spaced positions over the whole range).
    flexible : int
        Number of flexible modes (>= 1, at most N_d - 1).

    Returns
    -------
    LoadPositionSweep
    """
    if not isinstance(crane, Crane):
        raise ParameterError("crane", "must be a Crane", crane)
    k = check_integer("flexible", flexible, 1)
    lo, hi = crane.lifting_carriage.position_range
    if positions is None:
        h = np.linspace(lo, hi, 45) if hi > lo else np.array([lo])
    else:
        h = check_real_array("positions", np.atleast_1d(positions))
        if h.size == 0:
            raise ParameterError("positions", "must contain at least one position")
        if np.any(h < lo) or np.any(h > hi):
            raise ParameterError(
                "positions", f"must lie within position_range [{lo:g}, {hi:g}] m", h.tolist()
            )
    freqs = np.empty((h.size, k))
    for i, pos in enumerate(h):
        model = crane.model(load_position=float(pos))
        if k > model.dof - 1:
            raise ParameterError("flexible", f"must be <= N_d - 1 = {model.dof - 1}", flexible)
        freqs[i] = model.modes(k + 1).frequencies_hz[1:]
    names = tuple(f"f{j + 1}_hz" for j in range(k))
    return LoadPositionSweep(positions=h, frequencies_hz=freqs, names=names)


# -------------------------------------------------------------------- the report
@dataclass(frozen=True)
class ReportSection:
    """One analysis of a report.

    Attributes
    ----------
    key : str
        Short identifier, e.g. ``"fig3"``.
    title : str
        Heading shown on the index page.
    caption : str
        Caption shown under the figure.
    figures : tuple of Path
        The figure in each requested format.
    data : tuple of Path
        The CSV files behind the figure.
    """

    key: str
    title: str
    caption: str
    figures: tuple[Path, ...]
    data: tuple[Path, ...]


@dataclass(frozen=True)
class Report:
    """What :func:`generate_report` wrote.

    Attributes
    ----------
    crane : Crane
        The crane reported on.
    out_dir : Path
        The output folder.
    index : Path
        The index page (``index.html``).
    sections : tuple of ReportSection
        The analyses, in the order of the index page.
    parameters : Path
        The crane description as TOML (``crane.toml``), reproducible input.
    """

    crane: Crane
    out_dir: Path
    index: Path
    sections: tuple[ReportSection, ...]
    parameters: Path

    @property
    def files(self) -> tuple[Path, ...]:
        """Every file written, the index page last."""
        out: list[Path] = []
        for sec in self.sections:
            out.extend(sec.figures)
            out.extend(sec.data)
        out.append(self.parameters)
        out.append(self.index)
        return tuple(out)


def _check_formats(formats: object) -> tuple[str, ...]:
    if isinstance(formats, str):
        formats = (formats,)
    if not isinstance(formats, Sequence) or len(formats) == 0:
        raise ParameterError("formats", f"must be a non-empty list of {', '.join(FORMATS)}")
    out: list[str] = []
    for f in formats:
        if not isinstance(f, str) or f.lower() not in FORMATS:
            raise ParameterError("formats", f"each must be one of {', '.join(FORMATS)}", f)
        if f.lower() not in out:
            out.append(f.lower())
    return tuple(out)


class _Writer:
    """Writes figures and CSVs of one report into ``out_dir``, atomically."""

    def __init__(self, out_dir: Path, formats: tuple[str, ...], dpi: int) -> None:
        self.out_dir = out_dir
        self.formats = formats
        self.dpi = dpi

    def figure(self, fig: object, stem: str) -> tuple[Path, ...]:
        from .plotting import save_figure

        return tuple(
            save_figure(fig, self.out_dir / f"{stem}.{fmt}", dpi=self.dpi) for fmt in self.formats
        )

    def csv(self, name: str, text: str) -> Path:
        return atomic_write_text(self.out_dir / name, text)


def _crane_label(crane: Crane, load_position: float | None = None) -> str:
    """``"<name>, lifted load at $h_h$ = 44 m"`` for figure titles (matplotlib mathtext)."""
    h = crane.lifting_carriage.position if load_position is None else load_position
    name = crane.name.replace("$", r"\$")
    return f"{name}, lifted load at $h_h$ = {h:g} m"


def _modes_csv(modes: Modes) -> str:
    j = np.arange(modes.count)
    with np.errstate(divide="ignore"):
        period = np.where(modes.omega > 0, modes.periods, np.inf)
    return csv_text(
        ("mode", "frequency_hz", "omega_rad_s", "period_s", "damping_ratio", "modal_damping_1_s"),
        (j, modes.frequencies_hz, modes.omega, period, modes.damping_ratios, modes.modal_damping),
    )


def _damping_section(w: _Writer, crane: Crane, modes: Modes) -> ReportSection:
    from .plotting.modal import damping_ratio_curve, plot_damping_ratio

    damping = modes.damping
    pairs = crane.damping.pairs
    lo, hi = 0.05, 30.0
    if pairs is not None:
        lo = min(lo, 0.5 * min(p[0] for p in pairs))
        hi = max(hi, 2.0 * max(p[0] for p in pairs))
    f = np.geomspace(lo, hi, 400)
    total, mass_term, stiffness_term = damping_ratio_curve(damping, f)
    fig = plot_damping_ratio(
        damping,
        modes,
        pairs=pairs,
        frequency_range=(lo, hi),
        title=(
            "Figure 3: damping ratio vs natural frequency "
            f"(a = {damping.a:.4g} 1/s, b = {damping.b:.4g} s)\n{_crane_label(crane)}"
        ),
    )
    figures = w.figure(fig, "fig3_damping_ratio")
    data = (
        w.csv(
            "fig3_damping_ratio.csv",
            csv_text(
                ("frequency_hz", "damping_ratio", "mass_term", "stiffness_term"),
                (f, total, mass_term, stiffness_term),
            ),
        ),
        w.csv("modes.csv", _modes_csv(modes)),
    )
    spec = (
        "from the specification pairs "
        + ", ".join(f"ζ = {100 * z:g} % at {fp:g} Hz" for fp, z in pairs)
        if pairs is not None
        else "given directly"
    )
    n_in = int(
        np.count_nonzero((modes.frequencies_hz[1:] >= lo) & (modes.frequencies_hz[1:] <= hi))
    )
    caption = (
        f"Damping ratio ζ = a/(2{_A}) + b{_A}/2 (equation 22) of the Rayleigh damping D = aM + bS "
        f"(equation 18) with a = {damping.a:.4g} 1/s and b = {damping.b:.4g} s, {spec}. "
        f"Dots: the model's {n_in} flexible modes between {lo:g} and {hi:g} Hz. "
        "The rigid travel mode is "
        + ("damped by the literal aM term." if damping.rigid_body else "left undamped.")
    )
    return ReportSection("fig3", "Figure 3: Rayleigh damping", caption, figures, data)


def _mode_shape_section(w: _Writer, crane: Crane, modes: Modes) -> ReportSection:
    from .plotting.modal import normalised_mode_shapes, plot_mode_shapes

    count = min(4, modes.count - 1)
    z = np.linspace(0.0, modes.height, 451)
    shapes = normalised_mode_shapes(modes, z, count)
    lc = crane.lifting_carriage
    components = {
        "bottom frame (mast foot), 0 m": 0.0,
        f"hoist unit, {crane.hoist_unit.height:g} m": crane.hoist_unit.height,
        f"lifting carriage + payload, $h_h$ = {lc.position:g} m": lc.position,
        f"top guide frame (mast tip), {crane.height:g} m": crane.height,
    }
    fig = plot_mode_shapes(
        modes,
        count=count,
        heights=z,
        components=components,
        title=f"Mode shapes of the first {count} flexible modes\n{_crane_label(crane)}",
    )
    figures = w.figure(fig, "mode_shapes")
    data = (
        w.csv(
            "mode_shapes.csv",
            csv_text(("height_m", *(f"mode_{j + 1}" for j in range(count))), (z, *shapes.T)),
        ),
    )
    caption = (
        f"Horizontal displacement of the first {count} flexible modes along the mast "
        "(equation 15, read along the rigid elements), each normalised to a largest "
        "displacement of 1 and signed so that the tip moves positively. The displacement at "
        "the foot is the bottom frame's: in a free mode the travelling crane moves against "
        "the mast."
    )
    return ReportSection("mode_shapes", "Mode shapes", caption, figures, data)


def _sweep_section(w: _Writer, crane: Crane, points: int) -> ReportSection:
    from .plotting.modal import plot_frequencies_vs_load_position

    lo, hi = crane.lifting_carriage.position_range
    nd = crane.model().dof
    count = min(4, nd - 1)
    positions = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
    sweep = load_position_sweep(crane, positions, count)
    fig = plot_frequencies_vs_load_position(
        sweep.positions,
        sweep.frequencies_hz,
        current=crane.lifting_carriage.position,
        title=f"First {count} natural frequencies vs lifted-load position\n"
        + crane.name.replace("$", r"\$"),
    )
    figures = w.figure(fig, "frequencies_vs_load_position")
    data = (w.csv("frequencies_vs_load_position.csv", sweep.to_csv_text()),)
    caption = (
        f"Natural frequencies of the first {count} flexible modes for {sweep.positions.size} "
        f"lifted-load positions over the whole range {lo:g}{_DASH}{hi:g} m (a model is built "
        "at every position). The dashed line marks the configured load position."
    )
    return ReportSection(
        "frequencies_vs_load_position",
        "Natural frequencies against the lifted-load position",
        caption,
        figures,
        data,
    )


def paper_heights(crane: Crane) -> tuple[float, float, float]:
    """Heights in m of the paper's locations L1-L3: the mast tip, 2/3 and 1/3 of it.

    For the paper's 45 m mast these are 45, 30 and 15 m ("location L1 at the
    mast tip, L2 at approximately 30 m, L3 at approximately 15 m", section 5).
    L2 and L3 are rounded to the centimetre (short output names).
    """
    h = crane.height
    return (h, round(2.0 * h / 3.0, 2), round(h / 3.0, 2))


def _bode_sections(
    w: _Writer, crane: Crane, modes: Modes, points: int
) -> tuple[ReportSection, ReportSection]:
    from .frequency import frequency_response
    from .plotting.frequency import bode_figure

    lo, hi = 0.05, 30.0
    f = np.geomspace(lo, hi, points)
    heights = paper_heights(crane)
    label = _crane_label(crane)
    response = frequency_response(modes, f, heights=heights, label=label)
    tip = response.output_names[0]
    full = w.csv("fig4_frequency_response.csv", response.csv_text())

    def channel_csv(name: str, output: str) -> Path:
        i = response.output_index(output)
        return w.csv(
            name,
            csv_text(
                (
                    "frequency_hz",
                    f"{output}_magnitude",
                    f"{output}_magnitude_db",
                    f"{output}_phase_deg",
                ),
                (
                    f,
                    response.magnitude[i, 0],
                    response.magnitude_db[i, 0],
                    response.phase_deg[i, 0],
                ),
            ),
        )

    fig_a = bode_figure(
        response,
        outputs=[tip],
        title=f"Figure 4(a): tractive force F \u2192 mast-tip inclination ({heights[0]:g} m)\n"
        + label,
    )
    a = ReportSection(
        "fig4a",
        "Figure 4(a): Bode diagram, tractive force to mast-tip inclination",
        f"Frequency response from the tractive force on the bottom frame to the inclination of "
        f"the mast tip ({heights[0]:g} m; displacement at the tip minus that of the mast foot), "
        f"in dB re 1 m/N, by the modal sum of equation (23) over all {modes.count} modes with "
        "Rayleigh damping. Dotted lines: natural frequencies. The inclination stays finite at "
        "low frequency (the crane travels rigidly); "
        "fig4_frequency_response.csv also has L2, L3 and the velocity.",
        w.figure(fig_a, "fig4a_bode_tip_inclination"),
        (channel_csv("fig4a_bode_tip_inclination.csv", tip), full),
    )
    fig_b = bode_figure(
        response,
        outputs=["position"],
        title="Figure 4(b): tractive force F \u2192 crane position $q_1$\n" + label,
    )
    b = ReportSection(
        "fig4b",
        "Figure 4(b): Bode diagram, tractive force to crane position",
        "Frequency response from the tractive force to the crane (bottom-frame) position q_1 in "
        "dB re 1 m/N (equation 23). At low frequency the rigid travel mode dominates: "
        "1/(m_total s\u00b2), a slope of -40 dB/decade and -180\u00b0 phase; the mast "
        "modes appear as resonance/anti-resonance pairs.",
        w.figure(fig_b, "fig4b_bode_position"),
        (channel_csv("fig4b_bode_position.csv", "position"), full),
    )
    return a, b


def _case_section(w: _Writer, crane: Crane, number: int, time_step: float | None) -> ReportSection:
    from .cases import paper_case
    from .plotting.simulation import plot_time_response
    from .simulation import write_results_csv

    figure = number + 4
    position = None if number == 3 else crane.lifting_carriage.position
    case = paper_case(number, crane, dt=time_step, load_position=position)
    results = case.run()
    lv = case.levels
    force_kn = lv["force"] / 1e3
    stem = f"fig{figure}_case{number}"
    if number == 1:
        what = f"step tractive force of {force_kn:.3g} kN at t = {lv['start']:g} s"
    else:
        what = (
            f"travel cycle: accelerate, travel at {lv['travel_speed']:.3g} m/s, brake "
            f"({force_kn:.3g} kN, {lv['ramp_time']:g} s ramps)"
        )
    level = (
        f"The force level F = m_total \u00b7 {lv['acceleration']:g} m/s\u00b2 = {force_kn:.3g} kN "
        "is ours: the paper shows the shape of the force but not its level."
    )
    if number < 3:
        r = results[0]
        labels = [
            f"{name}: {z:g} m" + (" (tip)" if z == crane.height else "")
            for name, z in zip(case.height_labels, case.heights, strict=True)
        ]
        fig = plot_time_response(
            r.time,
            r.force,
            r.position,
            r.velocity,
            r.inclination,
            labels,
            title=f"Figure {figure}: simulation case {number}\n{what}\n"
            + _crane_label(crane, r.load_position),
        )
        where = ", ".join(labels)
        caption = (
            f"Simulation case {number}: {what}. {level} "
            "Panels: tractive force, crane position and velocity, mast inclination "
            f"(displacement relative to the mast foot) at {where}, with the lifted load at "
            f"h_h = {r.load_position:g} m. Modal superposition (equation 15) over all "
            f"{r.mode_count} modes, exact for the piecewise-linear force, "
            f"time step {r.step:g} s."
        )
        title = f"Figure {figure}: simulation case {number}"
    else:
        runs = [f"$h_{i + 1}$ = {r.load_position:g} m" for i, r in enumerate(results)]
        fig = plot_time_response(
            results[0].time,
            results[0].force,
            np.vstack([r.position for r in results]),
            np.vstack([r.velocity for r in results]),
            np.vstack([r.inclination[0] for r in results]),
            runs,
            run_labels=runs,
            inclination_title=f"tip inclination ({case.heights[0]:g} m)",
            title=f"Figure {figure}: simulation case 3, mast tip for five load positions\n"
            f"{what}\n" + crane.name.replace("$", r"\$"),
        )
        positions = ", ".join(f"{r.load_position:g}" for r in results)
        caption = (
            f"Simulation case 3: inclination of the mast tip ({case.heights[0]:g} m) "
            f"with the lifted load at five positions evenly spread over its range "
            f"(h = {positions} m), under the travel cycle of case 2 ({what}; the paper "
            f"does not state which force it used). {level} The crane position and velocity "
            "differ only slightly between the load positions."
        )
        title = "Figure 7: simulation case 3, five load positions"
    figures = w.figure(fig, stem)
    data = (write_results_csv(w.out_dir / f"{stem}.csv", results),)
    return ReportSection(f"fig{figure}", title, caption, figures, data)


# ------------------------------------------------------------------- index page
_CSS = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 1em 0; }
td, th { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.95em; color: #333; }
.files { font-size: 0.9em; }
"""


def _parameter_rows(crane: Crane, modes: Modes) -> list[tuple[str, str, str]]:
    lc = crane.lifting_carriage
    damping = modes.damping
    rows = [
        ("crane", html.escape(crane.name), ""),
        ("mast height", f"{crane.height:g}", "m"),
    ]
    for i, s in enumerate(crane.sections):
        rows.append(
            (
                f"mast section {i + 1}: length l, area A, second moment I, elements N",
                f"{s.length:g}, {s.area:g}, {s.second_moment:g}, {s.elements}",
                f"m, m², m⁴, {_DASH}",
            )
        )
    rows += [
        ("Young's modulus E", f"{crane.material.youngs_modulus:g}", "Pa"),
        ("density \u03c1", f"{crane.material.density:g}", "kg/m³"),
        ("mast mass", f"{crane.mast_mass:.6g}", "kg"),
        ("bottom frame mass", f"{crane.bottom_frame.mass:g}", "kg"),
        ("bottom-frame spiral spring S_b", f"{crane.bottom_frame.spring_stiffness:g}", "N·m/rad"),
        (
            "hoist unit mass, height",
            f"{crane.hoist_unit.mass:g}, {crane.hoist_unit.height:g}",
            "kg, m",
        ),
        ("top guide frame mass (at the tip)", f"{crane.top_guide_frame.mass:g}", "kg"),
        ("lifting carriage mass, payload", f"{lc.mass:g}, {lc.payload:g}", "kg"),
        ("lifted-load position h_h", f"{lc.position:g}", "m"),
        (
            "lifted-load position range",
            f"{lc.position_range[0]:g} {_DASH} {lc.position_range[1]:g}",
            "m",
        ),
        ("total mass", f"{crane.total_mass:.6g}", "kg"),
        ("rotary inertia of the elements", "on" if crane.rotary_inertia else "off", ""),
    ]
    if crane.damping.pairs is not None:
        rows.append(
            (
                "damping specification (f, ζ)",
                "; ".join(f"{f:g} Hz, {100 * z:g} %" for f, z in crane.damping.pairs),
                "",
            )
        )
    rows += [
        ("Rayleigh a, b (D = aM + bS)", f"{damping.a:.6g}, {damping.b:.6g}", "1/s, s"),
        ("rigid travel mode", "damped (aM)" if damping.rigid_body else "undamped", ""),
        ("degrees of freedom N_d", f"{sum(crane.elements) + 2}", ""),
    ]
    k = min(6, modes.count - 1)
    rows.append(
        (
            f"first {k} natural frequencies",
            ", ".join(f"{f:.4g}" for f in modes.frequencies_hz[1 : k + 1]),
            "Hz",
        )
    )
    return rows


def _index_html(crane: Crane, modes: Modes, sections: Sequence[ReportSection], toml: Path) -> str:
    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>Stacker crane report: {esc(crane.name)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>Stacker crane report: {esc(crane.name)}</h1>",
        "<p>Multi-body model of a single-mast stacker crane after Hajdu &amp; Gáspár. "
        "Every figure below has the CSV data it was drawn from next to it. "
        f'The crane description is in <a href="{esc(toml.name)}">{esc(toml.name)}</a> '
        "(input for <code>stackercrane report --config</code>).</p>",
        "<h2>Crane parameters</h2>",
        "<table>",
        "<tr><th>parameter</th><th>value</th><th>unit</th></tr>",
    ]
    for name, value, unit in _parameter_rows(crane, modes):
        parts.append(
            f'<tr><td>{esc(name)}</td><td class="num">{value}</td><td>{esc(unit)}</td></tr>'
        )
    parts.append("</table>")
    parts.append("<h2>Contents</h2><ul>")
    parts.extend(f'<li><a href="#{esc(s.key)}">{esc(s.title)}</a></li>' for s in sections)
    parts.append("</ul>")
    group = None
    for sec in sections:
        this = "Figures of the paper" if sec.key.startswith("fig") else "Beyond the paper"
        if this != group:
            parts.append(f"<h2>{this}</h2>")
            group = this
        parts.append(f'<h3 id="{esc(sec.key)}">{esc(sec.title)}</h3>')
        shown = next((p for p in sec.figures if p.suffix in (".png", ".svg")), None)
        parts.append("<figure>")
        if shown is not None:
            parts.append(f'<img src="{esc(shown.name)}" alt="{esc(sec.title)}">')
        parts.append(f"<figcaption>{esc(sec.caption)}</figcaption>")
        parts.append("</figure>")
        links = [f'<a href="{esc(p.name)}">{esc(p.name)}</a>' for p in (*sec.figures, *sec.data)]
        parts.append(f'<p class="files">Files: {", ".join(links)}</p>')
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


# --------------------------------------------------------------------- public API
def generate_report(
    crane: Crane,
    out_dir: str | os.PathLike[str],
    formats: Sequence[str] = ("png",),
    progress: ProgressCallback | None = None,
    *,
    sweep_points: int = 45,
    frequency_points: int = 1500,
    time_step: float | None = None,
    dpi: int = 130,
) -> Report:
    """Regenerate every analysis of the paper for ``crane`` into ``out_dir``.

    Writes one figure per requested format and the CSV data behind it for
    each analysis, ``crane.toml``, and last ``index.html``.  Every file is
    written atomically; files of an earlier report in the same folder are
    replaced whole.

    Files (``<fmt>`` = each of ``formats``; CSV units in the column names or
    SI: s, N, m, m/s, m/s², Hz, m/N):

    ========================================  ==========================================
    ``fig3_damping_ratio.<fmt>``               Figure 3; ``fig3_damping_ratio.csv``
                                               (frequency_hz, damping_ratio, mass_term,
                                               stiffness_term), ``modes.csv`` (all modes)
    ``fig4a_bode_tip_inclination.<fmt>``       Figure 4(a); its CSV and
                                               ``fig4_frequency_response.csv`` (L1-L3,
                                               position, velocity)
    ``fig4b_bode_position.<fmt>``              Figure 4(b); ``fig4b_bode_position.csv``
    ``fig5_case1.<fmt>``, ``fig6_case2``,      Figures 5-7; CSV time series of
    ``fig7_case3``                             :func:`stackercrane.simulation.write_results_csv`
    ``mode_shapes.<fmt>``                      first 4 flexible modes; ``mode_shapes.csv``
    ``frequencies_vs_load_position.<fmt>``     first 4 frequencies over the load range; CSV
    ``crane.toml``, ``index.html``             the input, and the page showing everything
    ========================================  ==========================================

    Parameters
    ----------
    crane : Crane
        The crane.  Its configured lifted-load position is used for Figures
        3-6 and the mode shapes; Figure 7 and the frequency sweep vary it.
    out_dir : path
        Output folder; created if missing.
    formats : sequence of str
        Figure formats, any of ``"png"``, ``"svg"``, ``"pdf"`` (default PNG).
    progress : callable, optional
        ``progress(step, total, label)`` called before each step (1-based).
    sweep_points : int
        Number of load positions of the frequency sweep (>= 2).
    frequency_points : int
        Number of log-spaced frequencies of the Bode diagrams, 0.05-30 Hz (>= 2).
    time_step : float, optional
        Time step of the simulation cases in s (default that of
        :func:`stackercrane.cases.paper_case`, 0.01 s).
    dpi : int
        Resolution of the PNG figures in dots per inch.

    Returns
    -------
    Report

    Examples
    --------
    >>> from stackercrane import Crane
    >>> report = generate_report(Crane(), "report")  # doctest: +SKIP
    >>> report.index  # doctest: +SKIP
    PosixPath('report/index.html')
    """
    if not isinstance(crane, Crane):
        raise ParameterError("crane", "must be a Crane", crane)
    fmts = _check_formats(formats)
    points = check_integer("sweep_points", sweep_points, 2)
    n_freq = check_integer("frequency_points", frequency_points, 2)
    dt = None if time_step is None else check_positive("time_step", time_step)
    dpi = check_integer("dpi", dpi, 10)
    if progress is not None and not callable(progress):
        raise ParameterError("progress", "must be callable as progress(step, total, label)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    w = _Writer(out, fmts, dpi)

    model = crane.model()
    modes = model.modes()

    steps: list[tuple[str, Callable[[], ReportSection | tuple[ReportSection, ...]]]] = [
        ("Figure 3: damping ratio vs natural frequency", lambda: _damping_section(w, crane, modes)),
        ("Figure 4: Bode diagrams", lambda: _bode_sections(w, crane, modes, n_freq)),
        ("Figure 5: simulation case 1", lambda: _case_section(w, crane, 1, dt)),
        ("Figure 6: simulation case 2", lambda: _case_section(w, crane, 2, dt)),
        (
            "Figure 7: simulation case 3 (five load positions)",
            lambda: _case_section(w, crane, 3, dt),
        ),
        ("mode shapes", lambda: _mode_shape_section(w, crane, modes)),
        ("natural frequencies vs load position", lambda: _sweep_section(w, crane, points)),
    ]
    total = len(steps) + 1
    sections: list[ReportSection] = []
    for i, (label, step) in enumerate(steps, start=1):
        if progress is not None:
            progress(i, total, label)
        result = step()
        sections.extend(result if isinstance(result, tuple) else (result,))
    if progress is not None:
        progress(total, total, "index page")
    toml = atomic_write_text(out / "crane.toml", crane.to_toml())
    index = atomic_write_text(out / "index.html", _index_html(crane, modes, sections, toml))
    return Report(crane=crane, out_dir=out, index=index, sections=tuple(sections), parameters=toml)
