"""``stackercrane sensitivity``: Sobol indices or Morris screening (TOML spec, SALib)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ._common import add_backend_arguments, add_limit_arguments, backend_from_args, limits_from_args


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``sensitivity`` sub-command."""
    p = subparsers.add_parser(
        "sensitivity",
        help="global sensitivity (Sobol or Morris, SALib) of the study quantities: NetCDF, figure",
        description="Compute the global sensitivity described by SPEC (TOML: base crane, "
        "[sensitivity] with the method, samples, seed and the inputs with their bounds, and "
        "the [quantities] of a sweep): first- and total-order Sobol indices with bootstrap "
        "confidence intervals, or Morris mu*, sigma. Writes to the folder OUT: "
        "sensitivity.nc and sensitivity.png. The samples are computed on the chosen backend.",
    )
    p.add_argument("spec", metavar="SPEC", help="sensitivity specification (TOML)")
    p.add_argument("--out", metavar="FOLDER", required=True, help="folder for the results")
    add_backend_arguments(p)
    p.add_argument("--json", action="store_true", help="print the indices as one JSON line")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no notes")
    add_limit_arguments(p, "dof", "samples", "file_size")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane sensitivity``."""
    from ..output.plotting import save_figure
    from ..output.plotting.optimise import plot_morris, plot_sobol
    from ..studies.sensitivity import load_sensitivity, sensitivity
    from ..studies.sweep.dataset import check_output, write_netcdf
    from ._common import check_input_file, check_out_folder, json_line, one_line

    limits = limits_from_args(args)
    spec_path = check_input_file("SPEC", args.spec, limits)
    out = check_out_folder("--out", args.out)
    check_output(out / "sensitivity.nc")
    backend = backend_from_args(args)
    spec = load_sensitivity(spec_path, limits=limits)

    def note(text: str) -> None:
        if not args.quiet:
            sys.stderr.write(f"stackercrane sensitivity: note: {one_line(text)}\n")

    result = sensitivity(spec, **backend, progress=not args.quiet, on_note=note)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        written.append(write_netcdf(result.dataset, out / "sensitivity.nc"))
        fig = plot_sobol(result.dataset) if spec.method == "sobol" else plot_morris(result.dataset)
        written.append(save_figure(fig, out / "sensitivity.png"))
    except BaseException:
        for done in written:
            done.unlink(missing_ok=True)
        raise
    if args.json:
        metrics = result.metrics()
        metrics["written"] = [str(w) for w in written]
        sys.stdout.write(json_line(metrics))
        return 0
    ds = result.dataset
    names = ("first_order", "total_order") if spec.method == "sobol" else ("mu_star", "sigma")
    lines = [f"{spec.method}: {spec.evaluations} evaluations, {result.seconds:.1f} s"]
    for i, o in enumerate(ds["output"].values):
        parts = []
        for j, p in enumerate(ds["parameter"].values):
            vals = [float(ds[n].values[i, j]) for n in names]
            text = "/".join(f"{v:.3g}" if math.isfinite(v) else "-" for v in vals)
            parts.append(f"{p} {text}")
        lines.append(f"  {o} ({'/'.join(names)}): " + ", ".join(parts))
    lines.extend(f"wrote {w}" for w in written)
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
