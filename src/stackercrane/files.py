"""Atomic file output: a file is either written whole or not at all."""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["FIGURE_FORMATS", "atomic_write", "atomic_write_text"]

#: file formats in which figures can be written (by suffix)
FIGURE_FORMATS = ("png", "svg", "pdf")


def atomic_write(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp_path)`` then rename ``tmp_path`` to ``path``.

    The temporary file sits in the same folder and keeps the suffix of
    ``path`` (so writers that look at the suffix, such as matplotlib, work).
    On any error, or an interrupt, the temporary file is removed and ``path``
    is left as it was.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, "no such folder", str(path.parent))
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
