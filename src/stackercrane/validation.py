"""Input validation shared by every layer of the library.

Every check raises :class:`ParameterError`, a :class:`ValueError` that names the
offending parameter and states what is admissible.  Nothing is clipped, rounded
or otherwise "fixed": invalid input is refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral, Real

import numpy as np

__all__ = [
    "ParameterError",
    "check_bool",
    "check_heights",
    "check_integer",
    "check_nonnegative",
    "check_positive",
    "check_real",
    "check_real_array",
]


class ParameterError(ValueError):
    """Invalid input; the message names the parameter and what is admissible.

    Attributes
    ----------
    parameter : str
        Dotted name of the offending parameter (e.g. ``"mast.sections[1].area"``).
    requirement : str
        What an admissible value looks like.
    """

    def __init__(self, parameter: str, requirement: str, value: object = None) -> None:
        self.parameter = parameter
        self.requirement = requirement if value is None else f"{requirement} (got {value!r})"
        super().__init__(f"{parameter}: {self.requirement}")

    def with_prefix(self, prefix: str) -> ParameterError:
        """Return the same error with ``prefix`` prepended to the parameter name."""
        return ParameterError(
            f"{prefix}.{self.parameter}" if prefix else self.parameter, self.requirement
        )


def check_real(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise :class:`ParameterError`.

    Booleans and strings are refused even though Python can convert them.
    """
    if isinstance(value, bool) or not isinstance(value, Real | np.floating | np.integer):
        raise ParameterError(name, "must be a real number", value)
    out = float(value)
    if not math.isfinite(out):
        raise ParameterError(name, "must be finite (not NaN or infinite)", value)
    return out


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a finite float > 0, or raise :class:`ParameterError`."""
    out = check_real(name, value)
    if out <= 0.0:
        raise ParameterError(name, "must be > 0", value)
    return out


def check_nonnegative(name: str, value: object) -> float:
    """Return ``value`` as a finite float >= 0, or raise :class:`ParameterError`."""
    out = check_real(name, value)
    if out < 0.0:
        raise ParameterError(name, "must be >= 0", value)
    return out


def check_integer(name: str, value: object, minimum: int = 1) -> int:
    """Return ``value`` as an int >= ``minimum``; floats such as 4.0 are refused."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ParameterError(name, f"must be an integer >= {minimum}", value)
    out = int(value)
    if out < minimum:
        raise ParameterError(name, f"must be an integer >= {minimum}", value)
    return out


def check_bool(name: str, value: object) -> bool:
    """Return ``value`` if it is a bool (``true``/``false``), else raise."""
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(name, "must be true or false", value)
    return bool(value)


def check_real_array(name: str, value: object, ndim: int = 1) -> np.ndarray:
    """Return ``value`` as a finite float64 array with ``ndim`` dimensions."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(name, "must be an array of real numbers") from None
    if arr.ndim != ndim:
        raise ParameterError(name, f"must be a {ndim}-dimensional array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, "must contain only finite values (no NaN or infinity)")
    return arr


def check_heights(name: str, heights: object, mast_height: float) -> np.ndarray:
    """Return heights (m) as a 1-D float array, each within ``[0, mast_height]``.

    A scalar is accepted and returned as a one-element array.
    """
    if isinstance(heights, Real) and not isinstance(heights, bool):
        heights = [heights]
    if isinstance(heights, str) or not isinstance(heights, Sequence | np.ndarray):
        raise ParameterError(name, "must be a height or a sequence of heights in metres", heights)
    arr = check_real_array(name, heights, ndim=1)
    if arr.size == 0:
        raise ParameterError(name, "must contain at least one height")
    if np.any(arr < 0.0) or np.any(arr > mast_height):
        raise ParameterError(
            name, f"heights must lie on the mast, within [0, {mast_height:g}] m", arr.tolist()
        )
    return arr
