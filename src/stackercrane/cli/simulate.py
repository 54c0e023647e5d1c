"""``stackercrane simulate``: time response to a tractive force (the paper's cases 1-3)."""

from __future__ import annotations

import argparse
import sys

from ..cases import TIME_STEP, paper_case
from ..forces import from_csv, step, uniform_step, uniform_time
from ..simulation import SimulationResult, simulate, write_results_csv
from ._common import CliError, add_crane_arguments, crane_from_args, parse_float_list

_DEFAULT_DURATION = 20.0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``simulate`` sub-command."""
    p = subparsers.add_parser(
        "simulate",
        help="time response to a tractive force (cases 1-3 of the paper)",
        description="Simulate the crane under a tractive force on the bottom frame by modal "
        "superposition (exact for a force linear between samples) and report the crane "
        "position, velocity, acceleration and the mast inclination at chosen heights. "
        "Without --case or --force, case 1 is run.",
    )
    add_crane_arguments(p)
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--case",
        type=int,
        choices=(1, 2, 3),
        help="the paper's case: 1 step force, 2 travel cycle, 3 travel cycle at five "
        "load positions (mast tip)",
    )
    src.add_argument(
        "--force",
        metavar="SPEC",
        help="step:NEWTONS (constant force from t = 0) or csv:FILE (columns time,force "
        "in s and N, joined linearly)",
    )
    p.add_argument("--duration", metavar="S", type=float, help="simulated time in s")
    p.add_argument("--dt", metavar="S", type=float, help=f"time step in s (default {TIME_STEP:g})")
    p.add_argument(
        "--heights",
        metavar="Z1,Z2,...",
        help="heights in m for the mast inclination (default 45,30,15 scaled to the "
        "mast; case 3: the tip)",
    )
    p.add_argument("--out", metavar="FILE.csv", help="write the time series to a CSV file")
    return p


def _force_input(args: argparse.Namespace) -> tuple[object, object]:
    spec = args.force
    kind, sep, value = spec.partition(":")
    if not sep or not value:
        raise CliError(f"--force: expected step:NEWTONS or csv:FILE, got {spec!r}")
    if kind == "step":
        try:
            amplitude = float(value)
        except ValueError:
            raise CliError(f"--force: step needs a force in N, got {value!r}") from None
        dt = TIME_STEP if args.dt is None else args.dt
        duration = _DEFAULT_DURATION if args.duration is None else args.duration
        time = uniform_time(duration, dt)
        return time, step(amplitude, time, t0=0.0)
    if kind == "csv":
        profile = from_csv(value)
        if args.dt is None and args.duration is None:
            if uniform_step(profile.time) is None:
                raise CliError(
                    f"--force: the times in {value} are not uniformly spaced; give --dt "
                    "to sample the force on a uniform grid"
                )
            return profile.time, profile.force
        dt = TIME_STEP if args.dt is None else args.dt
        duration = profile.end - profile.start if args.duration is None else args.duration
        time = uniform_time(duration, dt, start=profile.start)
        return time, profile.sample(time)
    raise CliError(f"--force: unknown kind {kind!r}; expected step:NEWTONS or csv:FILE")


def _summary(title: str, results: tuple[SimulationResult, ...]) -> str:
    first = results[0]
    lines = [
        title,
        f"t = {first.time[0]:g} .. {first.time[-1]:g} s, dt = {first.step:g} s, "
        f"{first.time.size} samples, {first.mode_count} modes, "
        f"peak force {abs(first.force).max() / 1e3:.4g} kN",
        "",
    ]
    head = f"{'load [m]':>8}  {'final pos [m]':>13}  {'max |v| [m/s]':>13}"
    head += "".join(f"  {'max |' + n + '| [mm]':>24}" for n in first.output_names)
    lines.append(head)
    for r in results:
        row = f"{r.load_position:>8.4g}  {r.position[-1]:>13.6g}  {abs(r.velocity).max():>13.6g}"
        row += "".join(f"  {1e3 * abs(x).max():>24.6g}" for x in r.inclination)
        lines.append(row)
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane simulate``."""
    crane = crane_from_args(args)
    heights = None if args.heights is None else parse_float_list(args.heights, "--heights")
    if args.force is not None:
        time, force = _force_input(args)
        model = crane.model()
        result = simulate(
            model,
            time,
            force,
            heights=[crane.height, crane.height * 30 / 45, crane.height * 15 / 45]
            if heights is None
            else heights,
        )
        results = (result,)
        title = f"{crane.name}: tractive force {args.force}"
    else:
        number = 1 if args.case is None else args.case
        if number == 3 and args.load_position is not None:
            raise CliError("--load-position: case 3 varies the load position; omit it")
        case = paper_case(
            number,
            crane,
            dt=args.dt,
            duration=args.duration,
            load_position=args.load_position,
            heights=heights,
        )
        results = case.run()
        title = f"{crane.name}: {case.title}"
    if args.out is not None:
        write_results_csv(args.out, results)
    sys.stdout.write(_summary(title, results) + "\n")
    if args.out is not None:
        sys.stdout.write(f"wrote {args.out}\n")
    return 0
