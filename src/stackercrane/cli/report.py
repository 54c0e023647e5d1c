"""``stackercrane report``: every figure of the paper, with its data, and an index page."""

from __future__ import annotations

import argparse
import sys

from ..core.files import FIGURE_FORMATS as FORMATS
from ._common import (
    CliError,
    add_backend_arguments,
    add_crane_arguments,
    add_limit_arguments,
    backend_from_args,
    check_out_folder,
    crane_from_args,
    limits_from_args,
    model_from,
    write_out,
)


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``report`` sub-command."""
    p = subparsers.add_parser(
        "report",
        help="regenerate the paper's figures (PNG/SVG/PDF + CSV) and an index page",
        description="Regenerate every analysis of Hajdu & Gáspár for the crane: Figure 3 "
        "(Rayleigh damping), Figure 4 (Bode diagrams), Figures 5-7 (simulation cases), mode "
        "shapes and natural frequencies against the load position. Each figure is written with "
        "the CSV data behind it; OUT/index.html shows them with the crane's parameters. "
        "The report is built in a hidden folder next to OUT and swapped in whole when "
        "complete: an interrupted run leaves the previous report or the new one. An existing "
        "OUT must be empty or an earlier report. Progress is printed on stderr.",
    )
    add_crane_arguments(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        default="report",
        help="output folder, created if missing (default: ./report)",
    )
    p.add_argument(
        "--format",
        metavar="FMT[,FMT]",
        default="png",
        help=f"figure formats, comma-separated, from {','.join(FORMATS)} (default: png)",
    )
    p.add_argument(
        "--rack",
        metavar="FILE",
        help="add the crane in this rack (TOML, see stackercrane cycles): the rack face by "
        "cycle time and fork waiting, throughput and energy by strategy (minutes for a "
        "large rack)",
    )
    add_backend_arguments(
        p, processes_help="with --rack: compute the cycles on N local worker processes"
    )
    add_limit_arguments(p, "dof", "file_size")
    return p


def _formats(text: str) -> tuple[str, ...]:
    fmts = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in FORMATS]
    if not fmts or bad:
        raise CliError(
            f"--format: expected a comma-separated list of {', '.join(FORMATS)}, got {text!r}"
        )
    return fmts


def _progress(step: int, total: int, label: str) -> None:
    sys.stderr.write(f"[{step}/{total}] {label}\n")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane report``."""
    from ..output.report import generate_report  # matplotlib is imported only when needed

    limits = limits_from_args(args)
    formats = _formats(args.format)
    check_out_folder("--out", args.out)
    crane = crane_from_args(args, limits)
    model_from(crane, limits)  # N_d bound and finite matrices before any work
    rack = None
    if args.rack is not None:
        from ..studies.warehouse import Rack
        from ._common import check_input_file

        rack = Rack.from_toml(check_input_file("--rack", args.rack, limits), crane, limits=limits)
    where = backend_from_args(args)
    if rack is not None and where["backend"] != "serial":
        from ..core.threads import blas_threads
        from ..studies.warehouse import rack_cycles

        sys.stderr.write("the crane in its rack: computing the cycles on the study backend\n")
        with blas_threads(1):
            rack = rack_cycles(crane, rack, **where)  # the report takes the cycles computed
    elif rack is None and where["backend"] != "serial":
        raise CliError("--processes, --workers and --scheduler need --rack")
    report = generate_report(crane, args.out, formats=formats, progress=_progress, rack=rack)
    count = sum(1 for p in report.files if p.is_file())
    write_out(f"wrote {count} files to {report.out_dir}; open {report.index}\n")
    return 0
