"""Fixtures for the classification tests; the synthetic generator lives with the signal tests."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

# The record generator is shared with tests/model/signal (no package there).
_SIGNAL_TESTS = str(Path(__file__).resolve().parent.parent / "signal")
if _SIGNAL_TESTS not in sys.path:
    sys.path.insert(0, _SIGNAL_TESTS)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(19970521)
