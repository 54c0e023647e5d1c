"""Shared pieces of the command line: argument parsing, crane loading, errors."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ..files import atomic_write, atomic_write_text
from ..parameters import Crane
from ..validation import ParameterError

__all__ = [
    "ArgumentParser",
    "CliError",
    "add_crane_arguments",
    "atomic_write",
    "atomic_write_text",
    "crane_from_args",
    "parse_float_list",
    "parse_int_list",
]


class CliError(Exception):
    """An error reported to the user as one line on stderr with exit status 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse parser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def parse_float_list(text: str, name: str) -> list[float]:
    """Parse ``"45,30,15"`` into floats; raise :class:`CliError` naming ``name``."""
    try:
        values = [float(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise CliError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise CliError(f"{name}: expected at least one number, got {text!r}")
    return values


def parse_int_list(text: str, name: str) -> list[int]:
    """Parse ``"4,12,30"`` into integers; raise :class:`CliError` naming ``name``."""
    try:
        values = [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise CliError(f"{name}: expected comma-separated integers, got {text!r}") from None
    if not values:
        raise CliError(f"{name}: expected at least one integer, got {text!r}")
    return values


def add_crane_arguments(parser: argparse.ArgumentParser, elements: bool = True) -> None:
    """Add ``--config``, ``--load-position`` and (optionally) ``--elements``."""
    parser.add_argument(
        "--config",
        metavar="FILE",
        help="crane description (TOML); default: the paper's crane",
    )
    parser.add_argument(
        "--load-position",
        metavar="H",
        type=float,
        help="lifted-load position h_h in m (default: the crane's own)",
    )
    if elements:
        parser.add_argument(
            "--elements",
            metavar="N1,N2,...",
            help="number of elements N_i per mast section, bottom to top",
        )


def crane_from_args(args: argparse.Namespace) -> Crane:
    """The crane selected by ``--config``/``--load-position``/``--elements``."""
    if args.config is None:
        crane = Crane()
    else:
        path = Path(args.config)
        if not path.is_file():
            raise CliError(f"--config: no such file: {args.config}")
        crane = Crane.from_toml(path)
    if getattr(args, "elements", None) is not None:
        crane = crane.with_elements(parse_int_list(args.elements, "--elements"))
    if args.load_position is not None:
        crane = crane.with_load_position(args.load_position)
    return crane


def run_guarded(func: Callable[[], int | None], prog: str) -> int:
    """Run ``func``; turn expected errors into one stderr line and status 2."""
    try:
        result = func()
    except (CliError, ParameterError) as err:
        sys.stderr.write(f"{prog}: error: {err}\n")
        return 2
    except OSError as err:
        where = f": {err.filename}" if getattr(err, "filename", None) else ""
        sys.stderr.write(f"{prog}: error: {err.strerror or err}{where}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted\n")
        return 130
    return 0 if result is None else int(result)


def split_argv(argv: Sequence[str] | None) -> list[str]:
    """``sys.argv[1:]`` when ``argv`` is None."""
    return list(sys.argv[1:] if argv is None else argv)
