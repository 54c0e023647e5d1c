"""``stackercrane bode``: frequency response (CSV) and Bode diagrams (PNG)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ._common import CliError, add_crane_arguments, crane_from_args, parse_float_list

CSV_NAME = "bode.csv"
INCLINATION_PNG = "bode_inclination.png"
POSITION_PNG = "bode_position.png"


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bode`` sub-command."""
    p = subparsers.add_parser(
        "bode",
        help="frequency response to the tractive force (CSV and Bode diagrams)",
        description="Frequency response of the damped crane to the tractive force, by the "
        "modal sum of equation (23): mast inclinations at the given heights, crane position "
        f"and velocity. Writes {CSV_NAME} (magnitudes in m/N, velocity in m/(s*N), phases in "
        f"degrees) and the Bode diagrams {INCLINATION_PNG} (Figure 4a) and {POSITION_PNG} "
        "(Figure 4b).",
    )
    add_crane_arguments(p)
    p.add_argument(
        "--heights",
        metavar="H1,H2,...",
        default="45,30,15",
        help="heights in m of the mast inclination outputs (default: 45,30,15)",
    )
    p.add_argument("--out", metavar="DIR", default=".", help="output folder (created; default: .)")
    p.add_argument(
        "--fmin", metavar="HZ", type=float, default=0.05, help="lowest frequency in Hz (0.05)"
    )
    p.add_argument(
        "--fmax", metavar="HZ", type=float, default=50.0, help="highest frequency in Hz (50)"
    )
    p.add_argument(
        "--points",
        metavar="N",
        type=int,
        default=2000,
        help="number of log-spaced frequencies (2000)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane bode``."""
    from ..frequency import frequency_response
    from ..plotting import save_figure  # matplotlib is imported only when needed
    from ..plotting.frequency import bode_figure

    heights = parse_float_list(args.heights, "--heights")
    if not (math.isfinite(args.fmin) and math.isfinite(args.fmax)) or not (
        0.0 < args.fmin < args.fmax
    ):
        raise CliError(
            f"--fmin/--fmax: need 0 < fmin < fmax in Hz, got {args.fmin:g} and {args.fmax:g}"
        )
    if args.points < 2:
        raise CliError(f"--points: must be at least 2, got {args.points}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out: not a folder: {args.out}")

    crane = crane_from_args(args)
    model = crane.model()
    freqs = np.logspace(np.log10(args.fmin), np.log10(args.fmax), args.points)
    response = frequency_response(model, freqs, heights=heights)

    out.mkdir(parents=True, exist_ok=True)
    inclinations = [n for n in response.output_names if n.startswith("inclination_")]
    written = [
        response.to_csv(out / CSV_NAME),
        save_figure(bode_figure(response, inclinations), out / INCLINATION_PNG),
        save_figure(bode_figure(response, ["position"]), out / POSITION_PNG),
    ]
    sys.stdout.write(
        f"{crane.name}, load position {model.load_position:g} m, N_d = {model.dof}: "
        f"{args.points} frequencies {args.fmin:g}-{args.fmax:g} Hz\n"
    )
    for path in written:
        sys.stdout.write(f"wrote {path}\n")
    return 0
