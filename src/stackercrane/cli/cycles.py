"""``stackercrane cycles``: cycle times, throughput and energy of a crane over its rack."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..core.files import FIGURE_FORMATS
from ..core.validation import ParameterError
from ._common import (
    CliError,
    add_backend_arguments,
    add_crane_arguments,
    add_limit_arguments,
    backend_from_args,
    check_finite,
    check_input_file,
    check_out_folder,
    crane_from_args,
    json_line,
    limits_from_args,
    model_from,
    positive_int,
    write_out,
)

#: cycles that can be asked for
CYCLES = ("single", "dual", "fem")
#: name of the JSON summary written into --out
SUMMARY_NAME = "summary.json"
#: name of the NetCDF dataset written into --out
DATASET_NAME = "cycles.nc"
#: figures written into --out (stem, what)
FIGURES = ("rack_cycle_time", "rack_waiting", "rack_strategies", "rack_distribution")


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``cycles`` sub-command."""
    from ..studies.warehouse import SHAPED, STRATEGIES

    p = subparsers.add_parser(
        "cycles",
        help="storage and retrieval cycles over a rack: cycle times, throughput, energy",
        description="Simulate every compartment move of the rack (travel while hoisting, the "
        "fork waiting until its error stays within the rack's tolerance) for each travel "
        "strategy and compose single-command cycles (every compartment), dual-command cycles "
        "(Monte Carlo over pairs, 95 %% confidence interval) and the FEM 9.851 cycles. Prints a "
        "table per strategy (or one JSON object with --json): mean single and dual cycle times, "
        "FEM 9.851 cycle times, cycles per hour, energy per cycle, worst fork waiting time, "
        "and what sway costs against a rigid mast. With --out DIR, writes cycles_<strategy>.csv "
        "(one row per compartment), strategies.csv, cycles.nc (CF-1.10 NetCDF4), summary.json "
        "and the figures, all or none. Progress is shown on stderr. Computed in this process "
        "(one BLAS thread), or on local worker processes or Dask (--processes, --workers, "
        "--scheduler): the same numbers on every backend.",
    )
    add_crane_arguments(p, elements=True)
    p.add_argument(
        "--rack",
        metavar="FILE",
        help="rack and duty (TOML, docs: warehouse); default: 40 columns over 80 m, levels "
        "2 m apart within the crane's load range",
    )
    p.add_argument(
        "--strategies",
        metavar="S[,S]",
        default=",".join(SHAPED),
        help=f"travel strategies, comma-separated, from {','.join(STRATEGIES)} "
        f"(default: {','.join(SHAPED)})",
    )
    p.add_argument(
        "--cycles",
        metavar="C[,C]",
        default=",".join(CYCLES),
        help="cycles from single,dual,fem (default: all; the single-command cycles always)",
    )
    p.add_argument(
        "--no-rigid",
        action="store_true",
        help="leave out the rigid-mast reference (and so the cost of sway)",
    )
    p.add_argument(
        "--level-pairs",
        metavar="N",
        type=positive_int,
        default=16,
        help="dual cycles: pairs of levels drawn (>= 2; default 16)",
    )
    p.add_argument(
        "--column-pairs",
        metavar="N",
        type=positive_int,
        default=12,
        help="dual cycles: pairs of columns drawn within each pair of levels (default 12)",
    )
    p.add_argument(
        "--seed", metavar="N", type=_seed, default=0, help="seed of the Monte Carlo (default 0)"
    )
    p.add_argument(
        "--modes",
        metavar="N",
        type=positive_int,
        default=3,
        help="modes of the mast kept in the move simulation (default 3)",
    )
    p.add_argument(
        "--fastest-samples",
        metavar="N",
        type=positive_int,
        help="the fastest strategy: its linear programs at N travel distances (>= 4) "
        "spread over the rack, every leg interpolated between them (default: one program "
        "per travel distance)",
    )
    add_backend_arguments(p)
    p.add_argument("--out", metavar="DIR", help="write the tables, dataset and figures here")
    p.add_argument(
        "--format",
        metavar="FMT[,FMT]",
        default="png",
        help=f"figure formats with --out, from {','.join(FIGURE_FORMATS)} (default: png); "
        "'none' for no figures",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_limit_arguments(p, "dof", "samples", "file_size")
    return p


def _progress_class():
    from ..studies.sweep import TextProgress

    class Progress(TextProgress):
        """The study's text bar, counting batches of moves (one pair of levels each)."""

        def __init__(self) -> None:
            super().__init__(1, 1, label="cycles")

        def update(self, chunks: int, points: int, force: bool = False) -> None:
            now = time.monotonic()
            if not force and now - self._last < 0.2 and chunks < self.total:
                return
            self._last = now
            filled = 30 * chunks // max(self.total, 1)
            self.stream.write(
                f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {chunks}/{self.total} "
                f"batches of moves, {now - self.start:.1f} s"
            )
            self.stream.flush()

    return Progress


def _progress_bar():
    return _progress_class()()


def _seed(text: str) -> int:
    """argparse type: an integer >= 0 (at most 20 digits)."""
    t = text.strip()
    if not t.isdigit() or len(t) > 20:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return int(t)


def _list(text: str, option: str, allowed: tuple[str, ...]) -> tuple[str, ...]:
    items = tuple(s.strip().lower() for s in text.split(",") if s.strip())
    bad = [s for s in items if s not in allowed]
    if not items or bad:
        raise CliError(
            f"{option}: expected a comma-separated list of {','.join(allowed)}, got {text!r}"
        )
    if len(set(items)) != len(items):
        raise CliError(f"{option}: names a value twice: {text!r}")
    return items


def _formats(text: str) -> tuple[str, ...]:
    if text.strip().lower() == "none":
        return ()
    return _list(text, "--format", FIGURE_FORMATS)


def _check_work(crane, rack, strategies, modes: int, limits) -> None:
    """Bound the samples of the longest move and the memory of one batch of moves.

    The longest move lasts at most the travel over the whole aisle plus the
    hoist over the whole lift plus three periods of the slowest mode (what a
    shaper adds); it is simulated on the engine's step, for every column of
    the rack at once and every strategy.
    """
    from ..core.limits import check_limit
    from ..motion import point_to_point
    from ..studies.warehouse import engine

    mech = engine.mechanics(crane, modes)
    L, H = rack.extent
    t = 0.0
    for dist, axis in ((L, rack.travel), (H, rack.hoist)):
        if dist > 0:
            v, a, j = axis.as_tuple()
            t += float(point_to_point(dist, v_max=v, a_max=a, j_max=j).duration)
    omega = float(min(mech.omega))
    t += 3.0 * 2.0 * math.pi / max(omega, 1e-300)
    samples = math.ceil(t / mech.step) + 1
    check_limit("--rack (samples of its longest move)", samples, limits, "max_samples")
    per_batch = samples * 2 * int(mech.omega.size) * rack.column_positions.size
    check_limit(
        "--rack (samples x states x columns x strategies of one batch of moves)",
        per_batch * max(len(strategies), 1),
        limits,
        "max_work",
    )


def _read_rack(args: argparse.Namespace, crane, limits):
    from ..studies.warehouse import Rack, default_rack

    if args.rack is None:
        return default_rack(crane)
    path = check_input_file("--rack", args.rack, limits)
    return Rack.from_toml(path, crane, limits=limits)


def _text(crane, rack, summary: dict[str, dict[str, float]], samples: int) -> str:
    nl, nc = rack.shape
    lines = [
        f"{crane.name} in {rack.name}: {nc} columns x {nl} levels ({rack.size} compartments), "
        f"fork tolerance ±{1e3 * rack.tolerance:g} mm, handling {rack.pick_time:g} + "
        f"{rack.drop_time:g} s",
        "",
        f"{'strategy':<10} {'single [s]':>10} {'[1/h]':>7} {'dual [s]':>16} {'[1/h]':>7} "
        f"{'FEM single':>10} {'FEM double':>10} {'kWh/cycle':>9} {'worst wait':>10} "
        f"{'sway [1/h]':>10}",
    ]

    def num(row, key, fmt):
        return format(row[key], fmt) if key in row else "-"

    for s, r in summary.items():
        dual = (
            f"{r['mean_dual_cycle_s']:.1f} ± {r['mean_dual_cycle_ci_s']:.1f}"
            if "mean_dual_cycle_s" in r
            else "-"
        )
        lines.append(
            f"{s:<10} {r['mean_single_cycle_s']:>10.2f} {r['single_throughput_per_h']:>7.1f} "
            f"{dual:>16} {num(r, 'dual_throughput_per_h', '.1f'):>7} "
            f"{num(r, 'fem_single_cycle_s', '.2f'):>10} {num(r, 'fem_double_cycle_s', '.2f'):>10} "
            f"{r['single_energy_kwh']:>9.4f} {r['worst_fork_waiting_s']:>10.2f} "
            f"{num(r, 'sway_cost_throughput_per_h', '.2f'):>10}"
        )
    lines.append("")
    lines.append(
        "single/dual: mean over the rack (random storage; dual by Monte Carlo over "
        f"{samples} pairs, 95 % interval); kWh/cycle: single-command cycle, electrical; "
        "sway: single cycles per hour lost against a rigid mast"
    )
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane cycles``."""
    from ..core.threads import blas_threads
    from ..studies.warehouse import rack_cycles
    from ..studies.warehouse.strategies import check_strategies

    limits = limits_from_args(args)
    cycles = _list(args.cycles, "--cycles", CYCLES)
    formats = _formats(args.format)
    if args.out is not None:
        check_out_folder("--out", args.out)
        from ..studies.sweep.dataset import check_output

        check_output(Path(args.out) / DATASET_NAME)  # the NetCDF engine is there before any work
    if args.level_pairs < 2:
        raise CliError("--level-pairs: expected an integer >= 2 (a confidence interval)")
    if args.fastest_samples is not None and args.fastest_samples < 4:
        raise CliError("--fastest-samples: expected an integer >= 4")
    backend = backend_from_args(args)
    crane = crane_from_args(args, limits)
    model_from(crane, limits)
    rack = _read_rack(args, crane, limits)
    try:
        strategies = check_strategies(args.strategies)
    except ParameterError as err:
        raise CliError(f"--strategies: {err}") from None
    _check_work(crane, rack, strategies, args.modes, limits)

    bar = None if args.quiet else _progress_bar()

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done, done)

    try:
        with blas_threads(1):
            result = rack_cycles(
                crane,
                rack,
                strategies,
                cycles=cycles,
                rigid=not args.no_rigid,
                level_pairs=args.level_pairs,
                column_pairs=args.column_pairs,
                seed=args.seed,
                modes=args.modes,
                progress=progress,
                fastest_samples=args.fastest_samples,
                **backend,
            )
    finally:
        if bar is not None:
            bar.close()
    summary = result.summary()
    for s, row in summary.items():
        check_finite(f"summary of {s}", list(row.values()))
    files: list[str] = []
    if args.out is not None:
        files = [str(p) for p in _write(args.out, crane, result, summary, formats)]
    if args.json:
        nl, nc = rack.shape
        data = {
            "crane": crane.name,
            "rack": rack.name,
            "columns": nc,
            "levels": nl,
            "compartments": rack.size,
            "fork_tolerance_m": rack.tolerance,
            "cycles": list(cycles),
            "dual_samples": int(result.samples),
            "seed": args.seed,
            "strategies": summary,
            "files": files,
        }
        write_out(json_line(data))
        return 0
    text = _text(crane, rack, summary, result.samples)
    if files:
        text += f"wrote {len(files)} files to {args.out}\n"
    write_out(text)
    return 0


def _write(out: str, crane, result, summary, formats: tuple[str, ...]) -> list[Path]:
    """Every output file, all or none (:func:`stackercrane.core.files.atomic_outputs`)."""
    from ..core.files import atomic_outputs
    from ..core.tables import csv_text
    from ..output.report.cycles import (
        compartment_table,
        cycles_dataset,
        strategies_table,
        write_netcdf,
    )

    folder = Path(out)
    texts = {f"cycles_{s}.csv": csv_text(*compartment_table(result, s)) for s in result.strategies}
    texts["strategies.csv"] = csv_text(*strategies_table(result))
    summary_json = json_line(
        {
            "crane": crane.name,
            "rack": result.rack.name,
            "strategy_index": list(result.strategies),
            "strategies": summary,
        }
    )
    ds = cycles_dataset(result, crane)
    figures = []
    if formats:
        from ..output.plotting.warehouse import (
            plot_cycle_distribution,
            plot_rack_face,
            plot_strategies,
        )

        figs = (
            plot_rack_face(result, "time"),
            plot_rack_face(result, "waiting"),
            plot_strategies(result),
            plot_cycle_distribution(result),
        )
        figures = list(zip(FIGURES, figs, strict=True))
    written: list[Path] = []
    with atomic_outputs() as group:
        group.folder(folder)
        for name, text in texts.items():
            group.path(folder / name).write_text(text, encoding="utf-8")
            written.append(folder / name)
        group.path(folder / SUMMARY_NAME).write_text(summary_json, encoding="utf-8")
        written.append(folder / SUMMARY_NAME)
        write_netcdf(ds, group.path(folder / DATASET_NAME))
        written.append(folder / DATASET_NAME)
        for stem, fig in figures:
            for fmt in formats:
                target = folder / f"{stem}.{fmt}"
                fig.savefig(group.path(target), dpi=130, format=fmt)
                written.append(target)
    sys.stderr.flush()
    return written
