"""``stackercrane modes``: natural frequencies and damping ratios."""

from __future__ import annotations

import argparse
import json
import math
import sys

from ._common import CliError, add_crane_arguments, crane_from_args


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``modes`` sub-command."""
    p = subparsers.add_parser(
        "modes",
        help="natural frequencies and damping ratios",
        description="Modal analysis of the crane: natural frequencies (rigid travel mode "
        "first) and Rayleigh damping ratios.",
    )
    add_crane_arguments(p)
    p.add_argument(
        "--count",
        metavar="K",
        type=int,
        default=None,
        help="number of modes to show, rigid mode included (default: 10, all with --json)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane modes``."""
    crane = crane_from_args(args)
    model = crane.model()
    count = args.count
    if count is not None and not 1 <= count <= model.dof:
        raise CliError(f"--count: must be between 1 and N_d = {model.dof}, got {count}")
    if count is None:
        count = model.dof if args.json else min(10, model.dof)
    modes = model.modes(count)
    zeta = modes.damping_ratios
    damp = modes.damping
    rigid_ratio = None if damp.rigid_body else 0.0
    if args.json:
        out = {
            "crane": crane.name,
            "dof": model.dof,
            "elements": list(crane.elements),
            "load_position": model.load_position,
            "frequencies_hz": [float(f) for f in modes.frequencies_hz],
            "omega_rad_s": [float(w) for w in modes.omega],
            "damping_ratios": [rigid_ratio, *(float(z) for z in zeta[1:])],
            "rayleigh": {"a": damp.a, "b": damp.b, "rigid_body": damp.rigid_body},
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    lines = [
        f"{crane.name}",
        f"load position h_h = {model.load_position:g} m, N_d = {model.dof} "
        f"(elements {','.join(map(str, crane.elements))}), "
        f"Rayleigh a = {damp.a:.6g} 1/s, b = {damp.b:.6g} s",
        "",
        f"{'mode':>4}  {'f [Hz]':>12}  {'omega [rad/s]':>14}  {'period [s]':>10}  {'zeta [%]':>9}",
    ]
    for j in range(modes.count):
        if j == 0:
            z = "drag" if damp.rigid_body else "0"
            lines.append(f"{0:>4}  {0.0:>12.6f}  {0.0:>14.6f}  {'inf':>10}  {z:>9}  rigid travel")
            continue
        f = modes.frequencies_hz[j]
        lines.append(
            f"{j:>4}  {f:>12.6f}  {modes.omega[j]:>14.6f}  {1.0 / f:>10.5f}  "
            f"{100.0 * zeta[j]:>9.4f}"
        )
    if not all(math.isfinite(x) for x in modes.omega):
        raise CliError("modal analysis produced non-finite frequencies")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
