"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# make the independent reference models (tests/reference) importable
sys.path.insert(0, str(Path(__file__).resolve().parent))

from stackercrane import Crane


@pytest.fixture
def paper_crane() -> Crane:
    """The paper's crane with the documented defaults."""
    return Crane()
