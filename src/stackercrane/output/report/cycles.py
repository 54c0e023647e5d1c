"""Report section and files of a crane in its rack: cycle times, throughput, energy.

What :func:`stackercrane.studies.warehouse.rack_cycles` computed
(:class:`~stackercrane.studies.warehouse.RackCycles`) is written here as

* one CSV per strategy, ``cycles_<strategy>.csv``: a row per compartment
  (level-major) with its travel position ``x_m`` and load position ``h_m``,
  the single-command cycle time, the fork waiting in the cycle and of its
  worst leg (s), the electrical energy of the cycle (J; travel and hoist),
  the peak and RMS drive force (N) and the peak drive power (W), and the
  mast's worst loads of the cycle's legs (:data:`STRUCTURE_FIELDS`: the
  bending moment, shear and stress at the foot, the smallest lift margin,
  the largest traction utilisation; the moment and stress at the further
  heights of the result), each where it is finite in every compartment;
* ``strategies.csv``: the per-strategy numbers of
  :meth:`RackCycles.summary` as columns, one row per strategy in the
  order of ``strategy_index`` (:func:`strategy_names` gives the names; CSV
  holds numbers only);
* a CF-1.10 dataset (:func:`cycles_dataset`, NetCDF4 through h5netcdf, the
  studies' engine) with dimensions ``strategy``, ``level`` and ``column``:
  the per-compartment fields over (strategy, level, column) and the
  per-strategy numbers over ``strategy``;
* the figures of :mod:`stackercrane.output.plotting.warehouse`.

:func:`cycles_section` adds this to ``stackercrane report`` when a rack is
given (``generate_report(..., rack=...)``, ``stackercrane report --rack``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core.validation import ParameterError
from .base import ReportSection, SectionWriter, Table

if TYPE_CHECKING:
    import xarray as xr

    from ...crane.parameters import Crane
    from ...studies.warehouse import Rack, RackCycles

__all__ = [
    "COMPARTMENT_FIELDS",
    "STRUCTURE_FIELDS",
    "SUMMARY_FIELDS",
    "compartment_table",
    "cycles_dataset",
    "cycles_section",
    "strategies_table",
    "strategy_names",
    "summary_rows",
    "write_netcdf",
]

#: per-compartment fields of :attr:`RackCycles.single`: (key, CSV/NetCDF name, units, long name)
COMPARTMENT_FIELDS = (
    ("time", "single_cycle_time", "s", "single-command cycle time (storage and retrieval mean)"),
    ("waiting", "fork_waiting_time", "s", "fork waiting for the mast in the cycle"),
    ("worst_waiting", "worst_fork_waiting_time", "s", "longest fork wait of one leg"),
    ("energy", "cycle_energy", "J", "electrical energy of the cycle, travel and hoist"),
    ("travel_energy", "travel_energy", "J", "electrical energy of the travel drive"),
    ("hoist_energy", "hoist_energy", "J", "electrical energy of the hoist drive"),
    ("peak_force", "peak_drive_force", "N", "largest travel drive force"),
    ("rms_force", "rms_drive_force", "N", "RMS travel drive force over the cycle"),
    ("peak_power", "peak_drive_power", "W", "largest travel drive power"),
)

#: per-compartment structural fields (the worst leg of the cycle), written where finite for
#: every compartment (a stress needs a section modulus, a traction a loaded drive wheel)
STRUCTURE_FIELDS = (
    ("peak_foot_moment", "peak_foot_moment", "N m", "largest bending moment at the mast foot"),
    ("peak_foot_shear", "peak_foot_shear", "N", "largest shear force at the mast foot"),
    ("peak_foot_stress", "peak_foot_stress", "Pa", "largest extreme-fibre stress at the foot"),
    ("min_lift_margin", "min_lift_margin", "1", "smallest wheel load over its static load"),
    ("peak_traction", "peak_traction_utilisation", "1", "largest |F| / (mu N_drive)"),
    ("min_front_wheel_load", "min_front_wheel_load", "N", "smallest front wheel load"),
    ("min_rear_wheel_load", "min_rear_wheel_load", "N", "smallest rear wheel load"),
)

#: per-strategy numbers of :meth:`RackCycles.summary`: (key, NetCDF name, units, long name);
#: the sway costs are against the rigid mast
SUMMARY_FIELDS = (
    ("mean_single_cycle_s", "mean_single_cycle_time", "s", "mean single-command cycle time"),
    ("single_throughput_per_h", "single_throughput", "h-1", "single-command cycles per hour"),
    ("single_energy_kwh", "mean_single_cycle_energy", "kW h", "mean energy of a single cycle"),
    ("single_energy_per_1000_kwh", "energy_per_1000_single_cycles", "kW h", "1000 single cycles"),
    ("worst_fork_waiting_s", "worst_fork_waiting", "s", "longest fork wait of one leg"),
    ("mean_fork_waiting_s", "mean_fork_waiting", "s", "mean fork waiting per single cycle"),
    ("peak_drive_force_n", "rack_peak_drive_force", "N", "largest travel drive force"),
    ("rms_drive_force_n", "rack_rms_drive_force", "N", "RMS travel drive force over the rack"),
    ("peak_drive_power_w", "rack_peak_drive_power", "W", "largest travel drive power"),
    ("mean_dual_cycle_s", "mean_dual_cycle_time", "s", "mean dual-command cycle time"),
    ("mean_dual_cycle_ci_s", "mean_dual_cycle_time_ci", "s", "its 95 % confidence half-width"),
    ("dual_throughput_per_h", "dual_throughput", "h-1", "dual-command cycles per hour"),
    ("dual_energy_kwh", "mean_dual_cycle_energy", "kW h", "mean energy of a dual cycle"),
    ("fem_single_cycle_s", "fem_single_cycle_time", "s", "FEM 9.851 single cycle time"),
    ("fem_double_cycle_s", "fem_double_cycle_time", "s", "FEM 9.851 double cycle time"),
    ("fem_single_throughput_per_h", "fem_single_throughput", "h-1", "FEM 9.851 single cycles/h"),
    ("fem_double_throughput_per_h", "fem_double_throughput", "h-1", "FEM 9.851 double cycles/h"),
    ("fem_single_energy_kwh", "fem_single_cycle_energy", "kW h", "FEM 9.851 single cycle energy"),
    ("sway_cost_single_s", "sway_cost_single_cycle", "s", "single cycle time lost to sway"),
    ("sway_cost_throughput_per_h", "sway_cost_throughput", "h-1", "single cycles/h lost to sway"),
    ("peak_foot_moment_nm", "rack_peak_foot_moment", "N m", "largest bending moment at the foot"),
    ("peak_foot_shear_n", "rack_peak_foot_shear", "N", "largest shear force at the foot"),
    ("peak_foot_stress_pa", "rack_peak_foot_stress", "Pa", "largest bending stress at the foot"),
    ("min_lift_margin", "rack_min_lift_margin", "1", "smallest wheel load over its static load"),
    ("min_front_wheel_load_n", "rack_min_front_wheel_load", "N", "smallest front wheel load"),
    ("min_rear_wheel_load_n", "rack_min_rear_wheel_load", "N", "smallest rear wheel load"),
    ("wheel_lift_compartments", "wheel_lift_compartments", "1", "compartments lifting a wheel"),
    ("peak_traction_utilisation", "rack_peak_traction", "1", "largest |F| / (mu N_drive)"),
    ("drive_lift_compartments", "drive_lift_compartments", "1", "compartments lifting the drive"),
    ("traction_violation_compartments", "traction_violations", "1", "compartments that slip"),
    ("traction_violation_fraction", "traction_violation_fraction", "1", "share that slips"),
)


def _height_fields(result: RackCycles) -> list[tuple[str, str, str, str, int]]:
    """(key, name, units, long name, height index) of the moments and stresses above the foot."""
    from ...core.signals import signal_label

    out = []
    for i, h in enumerate(np.asarray(getattr(result, "heights", np.zeros(1)))[1:], start=1):
        lab = signal_label(float(h))
        out.append(("peak_moments", f"peak_moment_{lab}", "N m", f"largest moment at {h:g} m", i))
        out.append(("peak_stresses", f"peak_stress_{lab}", "Pa", f"largest stress at {h:g} m", i))
    return out


def _summary_keys(result: RackCycles) -> list[tuple[str, str, str, str]]:
    """SUMMARY_FIELDS and the per-height peaks of the summary."""
    extra = []
    for _key, name, units, long_name, _i in _height_fields(result):
        unit = "nm" if units == "N m" else "pa"
        extra.append((f"{name}_{unit}", f"rack_{name}", units, long_name))
    return [*SUMMARY_FIELDS, *extra]


def _compartment_fields(result: RackCycles, names: tuple[str, ...]):
    """(name, units, long name, values per strategy) of every per-compartment field written.

    The fields of :data:`COMPARTMENT_FIELDS`, and the structural ones where
    they are finite in every compartment of every strategy in ``names``.
    """
    out = []
    for key, name, units, long_name in COMPARTMENT_FIELDS:
        out.append((name, units, long_name, [result.single[s][key] for s in names]))
    rows = [(k, n, u, ln, None) for k, n, u, ln in STRUCTURE_FIELDS] + _height_fields(result)
    for key, name, units, long_name, i in rows:
        if not all(key in result.single[s] for s in names):
            continue
        vals = [np.asarray(result.single[s][key], dtype=np.float64) for s in names]
        if i is not None:
            vals = [v[..., i] for v in vals]
        if all(np.all(np.isfinite(v)) for v in vals):
            out.append((name, units, long_name, vals))
    return out


def strategy_names(result: RackCycles) -> tuple[str, ...]:
    """The strategies of ``result`` in the order of ``strategy_index``."""
    return tuple(result.strategies)


def _check(result: object) -> RackCycles:
    from ...studies.warehouse import RackCycles

    if not isinstance(result, RackCycles):
        raise ParameterError("result", "must be the RackCycles of rack_cycles", result)
    return result


def compartment_table(result: RackCycles, strategy: str) -> tuple[list[str], list[np.ndarray]]:
    """Header and columns of ``cycles_<strategy>.csv`` (module notes), SI units."""
    result = _check(result)
    if strategy not in result.single:
        raise ParameterError("strategy", f"must be among {', '.join(result.strategies)}", strategy)
    rack = result.rack
    nl, nc = rack.shape
    comp = rack.compartments
    header = ["level", "column", "x_m", "h_m"]
    cols: list[np.ndarray] = [
        np.repeat(np.arange(1, nl + 1), nc).astype(np.float64),
        np.tile(np.arange(1, nc + 1), nl).astype(np.float64),
        comp[:, 0],
        comp[:, 1],
    ]
    for name, units, _, (values,) in _compartment_fields(result, (strategy,)):
        unit = units.lower().replace(" ", "")
        header.append(name if unit == "1" else f"{name}_{unit}")
        cols.append(np.asarray(values, dtype=np.float64).ravel())
    return header, cols


def summary_rows(result: RackCycles) -> dict[str, dict[str, float]]:
    """:meth:`RackCycles.summary` restricted to the keys present for every strategy."""
    summary = _check(result).summary()
    fields = _summary_keys(result)
    keys = [k for k, _, _, _ in fields if all(k in row for row in summary.values())]
    return {s: {k: float(row[k]) for k in keys} for s, row in summary.items()}


def strategies_table(result: RackCycles) -> tuple[list[str], list[np.ndarray]]:
    """Header and columns of ``strategies.csv``: ``strategy_index`` then the summary."""
    rows = summary_rows(result)
    names = strategy_names(result)
    keys = list(next(iter(rows.values())))
    header = ["strategy_index", *keys]
    cols = [np.arange(len(names), dtype=np.float64)]
    cols += [np.array([rows[s][k] for s in names]) for k in keys]
    return header, cols


def cycles_dataset(result: RackCycles, crane: Crane | None = None) -> xr.Dataset:
    """The result as a CF-1.10 :class:`xarray.Dataset` (module notes; SI units).

    Parameters
    ----------
    result : RackCycles
    crane : Crane, optional
        Its name goes into the attributes.

    Returns
    -------
    xarray.Dataset
        Dimensions ``strategy`` (names), ``level`` (coordinate
        ``load_position``, m) and ``column`` (coordinate ``travel_position``,
        m); a variable per field of :data:`COMPARTMENT_FIELDS` and of
        :data:`SUMMARY_FIELDS` present for every strategy.
    """
    import xarray as xr

    from ...studies.sweep.cf import CONVENTIONS

    result = _check(result)
    rack = result.rack
    names = strategy_names(result)
    data: dict[str, Any] = {}
    for name, units, long_name, values in _compartment_fields(result, names):
        arr = np.stack([np.asarray(v, dtype=np.float64) for v in values])
        data[name] = (
            ("strategy", "level", "column"),
            arr,
            {"units": units, "long_name": long_name},
        )
    rows = summary_rows(result)
    for key, var, units, long_name in _summary_keys(result):
        if key in rows[names[0]]:
            data[var] = (
                ("strategy",),
                np.array([rows[s][key] for s in names]),
                {"units": units, "long_name": long_name},
            )
    coords = {
        "strategy": ("strategy", np.array(names, dtype=str), {"long_name": "travel strategy"}),
        "load_position": (
            "level",
            rack.level_positions,
            {
                "units": "m",
                "long_name": "load position h of the compartment level",
                "standard_name": "height",
                "positive": "up",
            },
        ),
        "travel_position": (
            "column",
            rack.column_positions,
            {"units": "m", "long_name": "travel position x of the compartment column"},
        ),
    }
    x0, h0 = (float(v) for v in rack.io)
    attrs = {
        "Conventions": CONVENTIONS,
        "title": f"cycle times, throughput and energy of {rack.name}",
        "source": "stackercrane rack_cycles",
        "rack": rack.name,
        "io_point_m": [x0, h0],
        "pick_time_s": rack.pick_time,
        "drop_time_s": rack.drop_time,
        "fork_tolerance_m": rack.tolerance,
        "fem_points_fraction": rack.fem_points.ravel().tolist(),
        "dual_samples": int(result.samples),
    }
    if crane is not None:
        attrs["crane"] = crane.name
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` as NetCDF4 (h5netcdf) to ``path``, a new or temporary file.

    The caller makes it atomic (:func:`stackercrane.core.files.atomic_outputs`
    or :func:`~stackercrane.core.files.atomic_write`).
    """
    enc = {
        str(n): ({"zlib": True, "complevel": 4} if v.dtype.kind == "f" and v.ndim else {})
        for n, v in ds.variables.items()
    }
    ds.to_netcdf(path, engine="h5netcdf", encoding=enc)
    return Path(path)


# ------------------------------------------------------------------ report section
def cycles_section(
    w: SectionWriter, crane: Crane, rack: Rack, result: RackCycles | None = None
) -> tuple[ReportSection, ...]:
    """Sections of the rack: the rack face by cycle time and by waiting, strategies, spread.

    Parameters
    ----------
    w : SectionWriter
    crane : Crane
    rack : Rack
    result : RackCycles, optional
        Computed already; otherwise :func:`~stackercrane.studies.warehouse.rack_cycles`
        with the shaped strategies and the rigid mast.
    """
    from ...studies.warehouse import rack_cycles
    from ..plotting.warehouse import plot_cycle_distribution, plot_rack_face, plot_strategies

    if result is None:
        result = rack_cycles(crane, rack)
    result = _check(result)
    names = strategy_names(result)
    data = [w.csv(f"cycles_{s}.csv", *compartment_table(result, s)) for s in names]
    data.append(w.csv("strategies.csv", *strategies_table(result)))
    data_t = tuple(data)
    rows = summary_rows(result)
    header = ["strategy", "single cycle (s)", "single cycles/h", "energy/cycle (kWh)"]
    has_dual = "mean_dual_cycle_s" in rows[names[0]]
    has_fem = "fem_single_cycle_s" in rows[names[0]]
    if has_dual:
        header += ["dual cycle (s)", "dual cycles/h"]
    if has_fem:
        header += ["FEM single (s)", "FEM double (s)"]
    header += ["worst fork wait (s)", "sway cost (cycles/h)"]
    cells = []
    for s in names:
        r = rows[s]
        c = [s, f"{r['mean_single_cycle_s']:.2f}", f"{r['single_throughput_per_h']:.1f}"]
        c.append(f"{r['single_energy_kwh']:.4f}")
        if has_dual:
            c += [
                f"{r['mean_dual_cycle_s']:.1f} ± {r['mean_dual_cycle_ci_s']:.1f}",
                f"{r['dual_throughput_per_h']:.1f}",
            ]
        if has_fem:
            c += [f"{r['fem_single_cycle_s']:.2f}", f"{r['fem_double_cycle_s']:.2f}"]
        c.append(f"{r['worst_fork_waiting_s']:.2f}")
        c.append(f"{r['sway_cost_throughput_per_h']:.2f}" if "sway_cost_single_s" in r else "-")
        cells.append(tuple(c))
    table = Table(tuple(header), tuple(cells), (False,) + (True,) * (len(header) - 1))
    nl, nc = rack.shape
    what = f"{rack.name} ({nc} columns x {nl} levels, fork tolerance ±{1e3 * rack.tolerance:g} mm)"
    sections = [
        ReportSection(
            "rack_cycle_time",
            "Rack face: single-command cycle time",
            f"Single-command cycle time of every compartment of {what}, per travel strategy "
            "(mean of storage and retrieval, handling included).",
            w.figure(plot_rack_face(result, "time"), "rack_cycle_time"),
            data_t,
            table,
        ),
        ReportSection(
            "rack_waiting",
            "Rack face: fork waiting for the mast",
            "Time the fork waits after both axes have stopped until the fork error stays "
            f"within ±{1e3 * rack.tolerance:g} mm, summed over the cycle's legs.",
            w.figure(plot_rack_face(result, "waiting"), "rack_waiting"),
            data_t,
        ),
        ReportSection(
            "rack_strategies",
            "Throughput and energy per cycle by strategy",
            "Cycles per hour (single, dual and FEM 9.851 cycles) and electrical energy per "
            "cycle of each travel strategy; the rigid mast is the reference without sway.",
            w.figure(plot_strategies(result), "rack_strategies"),
            data_t,
        ),
        ReportSection(
            "rack_distribution",
            "Distribution of the single-command cycle time",
            "Share of the compartments whose single-command cycle takes at most t, per strategy "
            "(random storage: every compartment equally likely); the means marked.",
            w.figure(plot_cycle_distribution(result), "rack_distribution"),
            data_t,
        ),
    ]
    return tuple(sections)
