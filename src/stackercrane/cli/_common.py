"""Shared pieces of the command line: argument parsing, bounds, crane loading, errors.

Exit status of every command (also in each command's ``--help``):

* 0 -- success;
* 2 -- bad input (a usage error, an inadmissible value, a missing or
  unreadable file, work beyond a bound): exactly one line on stderr,
  nothing on stdout and no file written;
* 3 -- a computed result is not finite (NaN or infinity, e.g. a force so
  large that the response overflows float64): one line on stderr and no
  result file written;
* 130 -- interrupted (Ctrl-C); files are written atomically, so none is
  left half-written.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import math
import os
import stat
import sys
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.files import (
    FIGURE_FORMATS,
    atomic_outputs,
    atomic_write,
    atomic_write_text,
    output_target,
)
from ..core.limits import DEFAULT_LIMITS, Limits, check_limit
from ..core.tables import NonFiniteResultError
from ..core.validation import ParameterError
from ..crane.parameters import Crane

__all__ = [
    "EPILOG",
    "EXIT_BAD_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_FINITE",
    "EXIT_OK",
    "FREQUENCY_RANGE_HZ",
    "RANGES",
    "ArgumentParser",
    "CliError",
    "NonFiniteResultError",
    "add_crane_arguments",
    "add_limit_arguments",
    "add_tolerance_argument",
    "add_travel_arguments",
    "atomic_outputs",
    "atomic_write",
    "atomic_write_text",
    "call_with_limits",
    "check_figure_file",
    "check_finite",
    "check_input_file",
    "check_out_file",
    "check_out_folder",
    "crane_from_args",
    "discretisation",
    "finite_float",
    "fraction",
    "json_line",
    "limits_from_args",
    "model_from",
    "parse_float_list",
    "parse_int_list",
    "positive_int",
    "ranged_float",
    "run_guarded",
    "seconds",
    "travel_profile",
    "write_out",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_NOT_FINITE = 3
EXIT_INTERRUPTED = 130

#: the ``--help`` epilog of every command
EPILOG = (
    "exit status: 0 ok; 2 bad input (one line on stderr, nothing written); "
    "3 a result is not finite (one line on stderr, no result file written); "
    "130 interrupted."
)

#: admissible frequencies of ``bode`` in Hz (far beyond any crane mode on both sides)
FREQUENCY_RANGE_HZ = (1e-6, 1e6)

#: admissible magnitude (lowest, highest, unit) of each kind of command-line quantity.
#: Far beyond any crane on both sides, they keep every duration derived from them
#: finite (the longest phase of a move, d/v, a/j or v/a, is at most 1e11 s); the
#: work that a long move then asks for is bounded by ``--max-samples``.
RANGES: dict[str, tuple[float, float, str]] = {
    "distance": (1e-6, 1e5, "m"),
    "velocity": (1e-6, 1e3, "m/s"),
    "acceleration": (1e-6, 1e4, "m/s^2"),
    "jerk": (1e-6, 1e6, "m/s^3"),
    "sway": (1e-9, 1e3, "m"),
    "time": (1e-9, 1e8, "s"),
}

#: longest text accepted for one number (Python's int() refuses more than 4300 digits)
_MAX_NUMBER_TEXT = 100


class CliError(Exception):
    """An error reported to the user as one line on stderr with exit status 2."""


def one_line(text: object) -> str:
    """``text`` as a single printable line: control characters escaped, encodable."""
    s = str(text)
    out = []
    for ch in s:
        if ch in "\n\r\t\v\f" or (ord(ch) < 32) or ord(ch) == 127:
            out.append(repr(ch)[1:-1])
        else:
            out.append(ch)
    s = "".join(out)
    # lone surrogates (undecodable bytes of argv) would make writing fail
    return s.encode("utf-8", "backslashreplace").decode("utf-8")


def _write_stream(stream: object, text: str) -> None:
    encoding = getattr(stream, "encoding", None) or "utf-8"
    try:
        text.encode(encoding)
    except (UnicodeEncodeError, LookupError):
        text = text.encode(encoding, "backslashreplace").decode(encoding, "replace")
    stream.write(text)  # type: ignore[attr-defined]


def error_line(prog: str, message: object) -> None:
    """Write ``"<prog>: error: <message>"`` as exactly one line on stderr."""
    _write_stream(sys.stderr, f"{one_line(prog)}: error: {one_line(message)}\n")
    with contextlib.suppress(Exception):
        sys.stderr.flush()


def _finite_or_none(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    return value


def json_line(data: object) -> str:
    """``data`` as one line of strict JSON; a number that is not finite is ``null``.

    A value that is not a number by its nature (the settling time of a crane
    that never settles, inf) is reported as ``null``, never as ``Infinity``.
    """
    return json.dumps(_finite_or_none(data), allow_nan=False) + "\n"


def seconds(value: float, digits: int = 4) -> str:
    """A time in s for text output: ``"never"`` for inf (e.g. a sway that never settles)."""
    return f"{value:.{digits}f} s" if math.isfinite(value) else "never"


def write_out(text: str) -> None:
    """Write result text on stdout (unencodable characters escaped)."""
    _write_stream(sys.stdout, text.encode("utf-8", "backslashreplace").decode("utf-8"))


class ArgumentParser(argparse.ArgumentParser):
    """argparse parser whose usage errors are one line on stderr and exit status 2."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("epilog", EPILOG)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        error_line(self.prog, message)
        raise SystemExit(EXIT_BAD_INPUT)


# ------------------------------------------------------------------ argument types
def finite_float(text: str) -> float:
    """argparse type: a finite real number (``nan``, ``inf`` and overflow refused)."""
    if len(text) > _MAX_NUMBER_TEXT:
        raise argparse.ArgumentTypeError(f"number too long ({len(text)} characters)")
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def ranged_float(kind: str, *, signed: bool = False) -> Callable[[str], float]:
    """argparse type: a finite number of the kind ``kind`` of :data:`RANGES`.

    With ``signed`` the magnitude must lie in the range and either sign is
    accepted (zero is not); otherwise the value itself must lie in it.
    """
    lo, hi, unit = RANGES[kind]

    def parse(text: str) -> float:
        value = finite_float(text)
        if not lo <= (abs(value) if signed else value) <= hi:
            where = f"{lo:g} <= |{kind}| <= {hi:g}" if signed else f"{lo:g} <= {kind} <= {hi:g}"
            raise argparse.ArgumentTypeError(f"expected {where} {unit}, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


def fraction(text: str) -> float:
    """argparse type: a number strictly between 0 and 1 (a relative tolerance)."""
    value = finite_float(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (at most 100 digits)."""
    if len(text) > _MAX_NUMBER_TEXT:
        raise argparse.ArgumentTypeError(f"integer too long ({len(text)} characters)")
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def parse_float_list(text: str, name: str) -> list[float]:
    """Parse ``"45,30,15"`` into finite floats; raise :class:`CliError` naming ``name``."""
    parts = [x for x in text.split(",") if x.strip() != ""]
    if any(len(x) > _MAX_NUMBER_TEXT for x in parts):
        raise CliError(f"{name}: a number is too long")
    try:
        values = [float(x) for x in parts]
    except ValueError:
        raise CliError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise CliError(f"{name}: expected at least one number, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise CliError(f"{name}: expected finite numbers, got {text!r}")
    return values


def parse_int_list(text: str, name: str) -> list[int]:
    """Parse ``"4,12,30"`` into integers; raise :class:`CliError` naming ``name``."""
    parts = [x for x in text.split(",") if x.strip() != ""]
    if any(len(x) > _MAX_NUMBER_TEXT for x in parts):
        raise CliError(f"{name}: an integer is too long")
    try:
        values = [int(x) for x in parts]
    except ValueError:
        raise CliError(f"{name}: expected comma-separated integers, got {text!r}") from None
    if not values:
        raise CliError(f"{name}: expected at least one integer, got {text!r}")
    return values


# ------------------------------------------------------------------------- bounds
_LIMIT_FLAGS = {
    "dof": ("--max-dof", "max_dof", "largest number of degrees of freedom N_d"),
    "samples": (
        "--max-samples",
        "max_samples",
        "largest number of time samples (also scales the bound on samples x outputs)",
    ),
    "frequencies": (
        "--max-frequencies",
        "max_frequencies",
        "largest number of frequencies (also scales the bound on frequencies x outputs)",
    ),
    "file_size": ("--max-file-size", "max_file_size", "largest input file in bytes"),
}


def add_limit_arguments(parser: argparse.ArgumentParser, *which: str) -> None:
    """Add the ``--max-...`` options named in ``which`` (``dof``, ``samples``, ...)."""
    group = parser.add_argument_group("bounds on the size of the work")
    for key in which:
        flag, field, what = _LIMIT_FLAGS[key]
        default = getattr(DEFAULT_LIMITS, field)
        group.add_argument(
            flag,
            metavar="N",
            type=positive_int,
            dest=field,
            default=None,
            help=f"{what} (default {default:,})",
        )


def limits_from_args(args: argparse.Namespace) -> Limits:
    """The :class:`~stackercrane.core.limits.Limits` selected by the ``--max-...`` options.

    ``--max-samples`` and ``--max-frequencies`` raise the bound on the number
    of output values (``max_work``) in proportion to the defaults.
    """
    given = {
        field: getattr(args, field)
        for _, field, _ in _LIMIT_FLAGS.values()
        if getattr(args, field, None) is not None
    }
    d = DEFAULT_LIMITS
    work = d.max_work
    if "max_samples" in given:
        work = max(work, given["max_samples"] * (d.max_work // d.max_samples))
    if "max_frequencies" in given:
        work = max(work, given["max_frequencies"] * (d.max_work // d.max_frequencies))
    return Limits(**given, max_work=work)


def call_with_limits(func: Callable[..., object], *args: object, limits: Limits, **kwargs):
    """Call ``func(*args, **kwargs)``, passing ``limits=`` if ``func`` accepts it."""
    try:
        params = inspect.signature(func).parameters
    except (TypeError, ValueError):
        params = {}
    if "limits" in params:
        kwargs["limits"] = limits
    return func(*args, **kwargs)


# -------------------------------------------------------------------------- files
def _check_name(option: str, name: str, what: str = "file") -> None:
    """Refuse an empty name and one that no file system accepts (a NUL character)."""
    if name.strip() == "":
        raise CliError(f"{option}: expected a {what} name, got {name!r}")
    if "\x00" in name:
        raise CliError(f"{option}: a {what} name cannot contain a NUL character, got {name!r}")


def check_input_file(option: str, name: str, limits: Limits) -> Path:
    """An existing regular file of at most ``limits.max_file_size`` bytes."""
    _check_name(option, name)
    path = Path(name)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise CliError(f"{option}: no such file: {name}") from None
    except OSError as err:
        raise CliError(f"{option}: cannot read {name}: {err.strerror or err}") from None
    if stat.S_ISDIR(st.st_mode):
        raise CliError(f"{option}: is a folder, not a file: {name}")
    if not stat.S_ISREG(st.st_mode):
        raise CliError(f"{option}: not a regular file: {name}")
    check_limit(f"{option} {name}", st.st_size, limits, "max_file_size")
    return path


def check_out_file(option: str, name: str, suffixes: Sequence[str] | None = None) -> Path:
    """A path that a result file can be written to.

    Its folder must exist; a symbolic link is followed, a character device
    or a FIFO is written in place, anything else that is not a regular file
    is refused (:func:`stackercrane.core.files.output_target`).  With
    ``suffixes`` (e.g. ``(".png", ".svg", ".pdf")``) the name must end in
    one of them.
    """
    _check_name(option, name)
    path = Path(name)
    if name.endswith(("/", os.sep)) or path.is_dir():
        raise CliError(f"{option}: is a folder, expected a file name: {name}")
    try:
        output_target(path)
    except FileNotFoundError as err:
        raise CliError(f"{option}: no such folder: {err.filename}") from None
    except OSError as err:
        raise CliError(f"{option}: {err.strerror or err}: {name}") from None
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise CliError(f"{option}: expected a file name ending in {', '.join(suffixes)}: {name}")
    return path


def check_figure_file(option: str, name: str) -> Path:
    """:func:`check_out_file` for a figure: the suffix names its format (.png, .svg, .pdf)."""
    return check_out_file(option, name, tuple(f".{f}" for f in FIGURE_FORMATS))


def check_out_folder(option: str, name: str) -> Path:
    """An output folder: an existing folder or a name that can be created.

    Whether a folder can be made in it (or in its nearest existing parent)
    is tried at once, with an empty folder removed again.
    """
    _check_name(option, name, "folder")
    path = Path(name)
    if path.exists() and not path.is_dir():
        raise CliError(f"{option}: not a folder: {name}")
    # can anything be made there? probed now, so that the work is not lost at the end
    probe = path
    while not probe.is_dir():
        if probe == probe.parent or probe.exists():
            raise CliError(f"{option}: cannot make the folder {name}")
        probe = probe.parent
    try:
        os.rmdir(tempfile.mkdtemp(dir=probe, prefix=".stackercrane-probe-"))
    except OSError as err:
        raise CliError(f"{option}: cannot write in {probe}: {err.strerror or err}") from None
    return path


# ------------------------------------------------------------------------- travel
def add_travel_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--distance`` (m) and the drive limits ``--v-max``, ``--a-max``, ``--j-max``.

    The defaults are the paper's 20 m move at 4.16 m/s (250 m/min), 2 m/s²
    and 4 m/s³.
    """
    parser.add_argument(
        "--distance",
        type=ranged_float("distance", signed=True),
        default=20.0,
        help="travel in m (default 20; 1e-6 <= |distance| <= 1e5)",
    )
    parser.add_argument(
        "--v-max",
        type=ranged_float("velocity"),
        default=4.16,
        help="velocity limit, m/s (default 4.16; 1e-6 ... 1e3)",
    )
    parser.add_argument(
        "--a-max",
        type=ranged_float("acceleration"),
        default=2.0,
        help="acceleration limit, m/s² (default 2; 1e-6 ... 1e4)",
    )
    parser.add_argument(
        "--j-max",
        type=ranged_float("jerk"),
        default=4.0,
        help="jerk limit, m/s³ (default 4; 1e-6 ... 1e6)",
    )


def add_tolerance_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--tolerance``: the residual sway tolerance in m (default 5 mm)."""
    lo, hi, _ = RANGES["sway"]
    parser.add_argument(
        "--tolerance",
        type=ranged_float("sway"),
        default=0.005,
        help=f"residual sway tolerance in m (default 0.005; {lo:g} ... {hi:g})",
    )


#: a move whose end state is off rest by more than this (relative to its limits)
#: is not resolved by float64 times: its phases span too many orders of magnitude
_END_STATE_RTOL = 1e-9
#: the end acceleration that :mod:`stackercrane.response.moves` accepts as zero in any case, m/s²
_END_ACCELERATION_ATOL = 1e-12

_TRAVEL_FLAGS = "--distance/--v-max/--a-max/--j-max"


def travel_profile(
    distance: float,
    v_max: float,
    a_max: float,
    j_max: float | None,
    *,
    start: float = 0.0,
    flags: str = _TRAVEL_FLAGS,
):
    """The time-optimal rest-to-rest profile (m, s) of the flags, checked before any work.

    Refuses, naming ``flags``, a move that float64 times cannot resolve: one
    that does not end at rest to 1e-9 of its limits, because its phases
    differ in length by so many orders of magnitude that the short ones are
    lost in the rounding of the long ones.
    """
    from ..motion import point_to_point

    profile = point_to_point(distance, v_max=v_max, a_max=a_max, j_max=j_max, start=start)
    if profile.n_segments:
        p_end, v_end, a_end = profile.end_state
        bad = (
            abs(p_end - (start + distance)) > _END_STATE_RTOL * abs(distance)
            or abs(v_end) > _END_STATE_RTOL * v_max
            or (
                j_max is not None  # without a jerk limit the acceleration jumps to 0 at the end
                and abs(a_end) > max(_END_STATE_RTOL * a_max, _END_ACCELERATION_ATOL)
            )
        )
        if bad:
            raise CliError(
                f"{flags}: a move of {profile.duration:.4g} s whose shortest phase float64 "
                "times cannot resolve (it does not end at rest); bring the limits closer to "
                "each other"
            )
    return profile


# -------------------------------------------------------------------------- crane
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
        type=finite_float,
        help="lifted-load position h_h in m (default: the crane's own)",
    )
    if elements:
        parser.add_argument(
            "--elements",
            metavar="N1,N2,...",
            help="number of elements N_i per mast section, bottom to top",
        )


def _check_dof(crane: Crane, limits: Limits, option: str) -> None:
    check_limit(option, sum(crane.elements) + 2, limits, "max_dof")


def crane_from_args(args: argparse.Namespace, limits: Limits | None = None) -> Crane:
    """The crane selected by ``--config``/``--load-position``/``--elements``.

    The configuration file must be a regular file within ``--max-file-size``;
    the number of degrees of freedom must be within ``--max-dof``.
    """
    limits = DEFAULT_LIMITS if limits is None else limits
    if args.config is None:
        crane = Crane()
    else:
        path = check_input_file("--config", args.config, limits)
        crane = call_with_limits(Crane.from_toml, path, limits=limits)
        if not isinstance(crane, Crane):  # pragma: no cover - defensive
            raise CliError("--config: not a crane description")
        _check_dof(crane, limits, "--config elements")
    if getattr(args, "elements", None) is not None:
        counts = parse_int_list(args.elements, "--elements")
        check_limit("--elements", sum(max(n, 0) for n in counts) + 2, limits, "max_dof")
        crane = crane.with_elements(counts)
    if args.load_position is not None:
        crane = crane.with_load_position(args.load_position)
    return crane


def discretisation(crane: Crane) -> str:
    """One line that says how the mast is discretised (``N = (4,12,30), N_d = 48``)."""
    summary = getattr(crane, "discretisation_summary", None)
    if callable(summary):
        return one_line(summary())
    counts = ",".join(str(n) for n in crane.elements)
    text = f"N = ({counts}), N_d = {sum(crane.elements) + 2}"
    if getattr(crane, "elements_automatic", False):
        text += " (chosen automatically)"
    return text


def discretisation_json(crane: Crane) -> dict[str, object]:
    """``elements``, ``dof`` and ``elements_automatic`` for JSON output."""
    return {
        "elements": [int(n) for n in crane.elements],
        "dof": int(sum(crane.elements) + 2),
        "elements_automatic": bool(getattr(crane, "elements_automatic", False)),
        "discretisation": discretisation(crane),
    }


def check_finite(what: str, values: object) -> None:
    """Raise :class:`NonFiniteResultError` (exit status 3) if ``values`` has NaN/inf."""
    arr = np.asarray(values, dtype=np.float64).ravel()
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.argmax(bad))
        raise NonFiniteResultError(what, k, float(arr[k]))


def model_from(crane: Crane, limits: Limits, **kwargs: object):
    """``crane.model(**kwargs)`` within ``limits``, its matrices checked finite.

    NaN or infinity in M or S would reach LAPACK, which then prints on
    stdout; an overflowing crane description ends with exit status 3 instead.
    """
    _check_dof(crane, limits, "elements")
    model = call_with_limits(crane.model, limits=limits, **kwargs)
    check_finite("mass matrix M (the crane's parameters overflow float64)", model.mass_matrix)
    check_finite(
        "stiffness matrix S (the crane's parameters overflow float64)", model.stiffness_matrix
    )
    return model


def check_counts(option: str, count: float, limits: Limits, bound: str) -> int:
    """``check_limit`` for a count that may be a huge float (e.g. duration / dt)."""
    if not math.isfinite(count) or count > 1e18:
        count = 10**18
    return check_limit(option, math.ceil(count), limits, bound)


# ------------------------------------------------------------------------- errors
def run_guarded(func: Callable[[], int | None], prog: str) -> int:
    """Run ``func``; turn the documented errors into one stderr line and an exit status.

    Documented errors: :class:`CliError`, :class:`~stackercrane.ParameterError`
    (and its subclasses), :class:`UnicodeError` (undecodable input),
    :class:`OSError`, :class:`MemoryError` and :class:`RecursionError` exit
    with status 2; :class:`~stackercrane.core.tables.NonFiniteResultError` with
    status 3; Ctrl-C with 130.  Anything else is a bug and shows its
    traceback.  Warnings (e.g. numpy overflow) are not printed: a result that
    overflows is caught as not finite.
    """
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            result = func()
    except NonFiniteResultError as err:
        error_line(prog, f"result not finite, nothing written: {err}")
        return EXIT_NOT_FINITE
    except (CliError, ParameterError, UnicodeError) as err:
        error_line(prog, err)
        return EXIT_BAD_INPUT
    except OSError as err:
        where = f": {err.filename}" if getattr(err, "filename", None) else ""
        error_line(prog, f"{err.strerror or err}{where}")
        return EXIT_BAD_INPUT
    except MemoryError:
        error_line(prog, "not enough memory for this work; ask for less (see --help for bounds)")
        return EXIT_BAD_INPUT
    except RecursionError:
        error_line(prog, "input nested too deeply")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _write_stream(sys.stderr, f"{one_line(prog)}: interrupted\n")
        return EXIT_INTERRUPTED
    return EXIT_OK if result is None else int(result)


def split_argv(argv: Sequence[str] | None) -> list[str]:
    """``sys.argv[1:]`` when ``argv`` is None."""
    return list(sys.argv[1:] if argv is None else argv)


def add_backend_arguments(p: argparse.ArgumentParser, processes_help: str | None = None) -> None:
    """``--processes``, ``--workers``, ``--scheduler`` or ``--serial`` (the study backends)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        metavar="N",
        type=positive_int,
        help="start a Dask LocalCluster of N single-threaded workers (needs the [sweep] extra)",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="use a running Dask scheduler at ADDRESS"
    )
    where.add_argument(
        "--processes",
        metavar="N",
        type=positive_int,
        help=processes_help or "use N local worker processes",
    )
    where.add_argument(
        "--serial", action="store_true", help="compute in this process (the default)"
    )


def backend_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments ``backend``, ``workers``, ``scheduler`` of the API."""
    from ..studies.sweep.backends import check_scheduler

    if args.workers is not None:
        return {"backend": "dask", "workers": args.workers}
    if args.processes is not None:
        return {"backend": "processes", "workers": args.processes}
    if args.scheduler is not None:
        try:
            return {"backend": "dask", "scheduler": check_scheduler(args.scheduler)}
        except ParameterError as err:
            raise CliError(f"--scheduler: {err.requirement}") from None
    return {"backend": "serial"}
