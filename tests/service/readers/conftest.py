"""A seeded generator and a float32-exact test signal for the reader tests."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture
def samples(rng: np.random.Generator) -> np.ndarray:
    return rng.standard_normal(4096).astype(np.float32)
