"""``stackercrane sweep``: a parameter sweep or Monte Carlo study to NetCDF4 or Zarr."""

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
    positive_int,
)


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``sweep`` sub-command."""
    p = subparsers.add_parser(
        "sweep",
        help="parameter sweep or Monte Carlo study (TOML spec) to a NetCDF4 or Zarr dataset",
        description="Compute a design study described by SPEC (TOML: base crane, parameters by "
        "their path in the crane description as lists, ranges, factors or distributions, and "
        "the quantities) and write it as a CF-1.10 xarray dataset: NetCDF4 (OUT.nc, h5netcdf) "
        "or a Zarr store (OUT.zarr). Finished chunks are kept in the Zarr store OUT.parts "
        "until OUT is written, so an interrupted run continues with --resume. The values do "
        "not depend on the backend or the chunking (one BLAS thread everywhere). Progress "
        "and notes are shown on stderr.",
    )
    p.add_argument("spec", metavar="SPEC", help="study specification (TOML)")
    p.add_argument(
        "--out", metavar="FILE", required=True, help="dataset to write: .nc (NetCDF4) or .zarr"
    )
    add_backend_arguments(
        p,
        processes_help="use N local worker processes, no Dask needed; a study too small to "
        "repay their start-up is computed in this process (and the output says so)",
    )
    p.add_argument("--resume", action="store_true", help="continue an interrupted run")
    p.add_argument(
        "--chunk-size",
        metavar="N",
        type=positive_int,
        help="largest number of points per chunk (default: the spec's, 256; with workers "
        "about four chunks per worker)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no notes")
    add_limit_arguments(p, "dof", "samples", "file_size")
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``stackercrane sweep``."""
    from ..studies.sweep import WorkerLostError, load_spec, parts_folder, run_study
    from ..studies.sweep.dataset import check_output
    from ._common import check_input_file, check_out_file, one_line

    limits = limits_from_args(args)
    spec_path = check_input_file("SPEC", args.spec, limits)
    if args.out.strip() == "" or args.out.rstrip("/\\") == "":
        raise CliError(f"--out: expected a file name, got {args.out!r}")
    out = Path(args.out.rstrip("/\\")) if args.out.endswith((".zarr/", ".zarr\\")) else None
    if out is None:
        out = Path(args.out)
        if out.suffix.lower() != ".zarr":
            out = check_out_file("--out", args.out)
    if not out.parent.is_dir():
        raise CliError(f"--out: no such folder: {out.parent}")
    check_output(out)  # the engine is there before any work
    if out.suffix.lower() == ".zarr" and out.exists() and not out.is_dir():
        raise CliError(f"--out: exists and is not a Zarr store (a folder): {out}")
    where = backend_from_args(args)
    spec = load_spec(spec_path, limits=limits)
    backend, workers = where["backend"], where.get("workers")
    auto = backend == "processes"
    notes: list[str] = []

    def note(text: str) -> None:
        notes.append(text)
        if not args.quiet:
            sys.stderr.write(f"stackercrane sweep: note: {one_line(text)}\n")
            sys.stderr.flush()

    try:
        ds = run_study(
            spec,
            out,
            backend=backend,
            workers=workers,
            scheduler=args.scheduler,
            resume=args.resume,
            chunk_size=args.chunk_size,
            progress=not args.quiet,
            on_note=note,
            serial_when_faster=auto,
        )
    except WorkerLostError as err:
        kept = parts_folder(out)
        where = f"; the finished chunks are kept in {kept} (--resume)" if kept.exists() else ""
        raise CliError(f"{err}{where}") from None
    except KeyboardInterrupt:
        kept = parts_folder(out)
        if kept.exists():
            sys.stderr.write(
                f"stackercrane sweep: note: finished chunks kept in {kept} (--resume)\n"
            )
        raise
    valid = int(ds["valid"].sum())
    how = (
        "in this process"
        if backend == "serial" or any("this process" in n for n in notes)
        else (f"on {workers} worker processes" if backend == "processes" else "on Dask")
    )
    sys.stdout.write(
        f"wrote {out}: {spec.kind.replace('_', ' ')} study, {spec.size} points "
        f"({valid} valid), parameters {', '.join(p.variable for p in spec.parameters)}; "
        f"computed {how}\n"
    )
    return 0
