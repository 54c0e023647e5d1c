"""``stackercrane optimise``: the best crane that meets its constraints (TOML spec)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import (
    CliError,
    add_backend_arguments,
    add_limit_arguments,
    backend_from_args,
    limits_from_args,
)


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``optimise`` sub-command."""
    p = subparsers.add_parser(
        "optimise",
        help="design optimisation (TOML spec): optimal crane TOML, NetCDF history/front, figure",
        description="Solve the design optimisation described by SPEC (TOML: base crane, "
        "[optimise] with design variables by their path in the crane description and "
        "bounds, the objective(s), constraints on any quantity, and the [quantities] of a "
        "sweep). Writes to the folder OUT: crane.toml (the best feasible crane), "
        "optimisation.nc (the history of every evaluation; with nsga2 front.nc, the Pareto "
        "front, too) and optimisation.png. Batches of candidates are computed on the "
        "chosen backend. Progress is shown on stderr.",
    )
    p.add_argument("spec", metavar="SPEC", help="optimisation specification (TOML)")
    p.add_argument("--out", metavar="FOLDER", required=True, help="folder for the results")
    add_backend_arguments(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    p.add_argument("--quiet", action="store_true", help="no progress and no notes")
    add_limit_arguments(p, "dof", "samples", "file_size")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane optimise``."""
    from ..output.plotting import save_figure
    from ..output.plotting.optimise import plot_optimisation, plot_pareto
    from ..studies.optimise import load_optimise, optimise
    from ..studies.sweep.dataset import check_output, write_netcdf
    from ._common import check_input_file, check_out_folder, json_line, one_line

    limits = limits_from_args(args)
    spec_path = check_input_file("SPEC", args.spec, limits)
    out = check_out_folder("--out", args.out)
    check_output(out / "optimisation.nc")
    backend = backend_from_args(args)
    spec = load_optimise(spec_path, limits=limits)

    def note(text: str) -> None:
        if not args.quiet:
            sys.stderr.write(f"stackercrane optimise: note: {one_line(text)}\n")

    result = optimise(spec, **backend, progress=not args.quiet, on_note=note)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        crane_path = out / "crane.toml"
        result.crane.write_toml(crane_path)
        written.append(crane_path)
        written.append(write_netcdf(result.history, out / "optimisation.nc"))
        if result.front is not None:
            written.append(write_netcdf(result.front, out / "front.nc"))
            fig = plot_pareto(result.history, result.front)
        else:
            fig = plot_optimisation(result.history)
        written.append(save_figure(fig, out / "optimisation.png"))
    except BaseException:
        for done in written:
            done.unlink(missing_ok=True)
        raise
    metrics = result.metrics()
    metrics["written"] = [str(w) for w in written]
    if args.json:
        sys.stdout.write(json_line(metrics))
    else:
        state = "feasible" if result.feasible else "NOT feasible (least violation)"
        lines = [
            f"{spec.method}: {result.message} ({result.evaluations} designs in "
            f"{result.batches} batches, {result.seconds:.1f} s); best design {state}:"
        ]
        for v, x in zip(spec.variables, result.x, strict=True):
            lines.append(f"  {v.name} = {x:.6g}{'' if v.units == '1' else ' ' + v.units}")
        for o, f in zip(spec.objectives, result.objectives, strict=True):
            lines.append(f"  {o.sense} {o.label}: {f:.6g} {o.units}")
        for c, q in zip(spec.constraints, result.constraint_values, strict=True):
            lines.append(f"  {c.describe()}: {q:.6g}")
        if result.front is not None:
            lines.append(f"  Pareto front: {result.front.sizes['design']} designs")
        lines.extend(f"wrote {w}" for w in written)
        sys.stdout.write("\n".join(lines) + "\n")
    if not result.feasible:
        raise CliError("no design meets every constraint; the least violating one is written")
    return 0
