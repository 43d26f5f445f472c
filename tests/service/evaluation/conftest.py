"""Fixtures of the evaluation tests: a small synthetic dataset directory."""

from __future__ import annotations

from pathlib import Path

import pytest
from bcm_eval_synthetic import write_dataset


@pytest.fixture(scope="session")
def synthetic_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Six synthetic records (2 healthy, 2 outer, 2 inner) in the dataset format."""
    return write_dataset(tmp_path_factory.mktemp("synthetic"))


@pytest.fixture(scope="session")
def in_process(synthetic_dir: Path):  # type: ignore[no-untyped-def]
    """The reference run: in this process, signature matching off (fast)."""
    from service.evaluation import evaluate_dataset

    return evaluate_dataset(synthetic_dir, workers=1, model_matching=False)
