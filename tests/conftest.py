"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# The models of the test suite are small (N_d of tens to hundreds): a BLAS
# thread pool only adds contention, five times slower on a loaded machine; with
# a pytest-xdist worker per core, two BLAS threads per worker made a numerical
# part of the suite 15-20 % slower than one. Set before NumPy is first imported
# (the workers inherit it); an explicit setting is kept.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# Continuous integration explores a fixed set of examples (reproducible runs);
# local runs draw new random cranes every time.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

# make the independent reference models (tests/reference) importable
sys.path.insert(0, str(Path(__file__).resolve().parent))

from stackercrane import Crane  # noqa: E402


def pytest_addoption(parser: pytest.Parser, pluginmanager: pytest.PytestPluginManager) -> None:
    """Without pytest-xdist, accept its options of the configuration (pyproject.toml).

    The suite then runs in one process, as it does with ``-n 0``.
    """
    if not pluginmanager.hasplugin("xdist"):
        group = parser.getgroup("xdist", "pytest-xdist is not installed: one process")
        group.addoption("--numprocesses", default=None, help="ignored without pytest-xdist")
        group.addoption("--dist", default="no", help="ignored without pytest-xdist")


@pytest.fixture
def paper_crane() -> Crane:
    """The paper's crane with the documented defaults."""
    return Crane()
