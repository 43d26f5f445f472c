"""Fixtures for the signal-analysis tests: a seeded rng."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20100523)
