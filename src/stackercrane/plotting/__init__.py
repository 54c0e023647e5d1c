"""Figures (matplotlib, non-interactive Agg backend).

One sub-module per topic; every function takes computed results (never
computes models itself) and returns a :class:`matplotlib.figure.Figure`.
:func:`save_figure` writes a figure atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from matplotlib.figure import Figure

from ..files import atomic_write

__all__ = ["new_figure", "save_figure"]


def new_figure(
    rows: int = 1, cols: int = 1, *, width: float = 8.0, height: float = 5.0, sharex: bool = False
):
    """A figure with a grid of axes, independent of pyplot's global state.

    Returns
    -------
    (Figure, ndarray of Axes)
    """
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 130) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix: .png, .svg, .pdf) atomically."""
    path = Path(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".")))
    return path
