"""``evaluate --sample N``: each label keeps its share, every label is seen, the seed
decides the draw, and the manifest order is kept."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

import pytest

from service.evaluation.sampling import stratified_sample


def _records(counts: dict[str, int]) -> list:  # type: ignore[type-arg]
    labels = [label for label, count in counts.items() for _ in range(count)]
    return [SimpleNamespace(label=label, row=i + 2) for i, label in enumerate(labels)]


def test_shares_follow_the_label_counts_and_every_label_is_seen() -> None:
    records = _records({"outer": 48, "inner": 32, "ball": 19, "healthy": 1})
    sample = stratified_sample(records, 10, seed=0)
    assert Counter(r.label for r in sample) == {"outer": 4, "inner": 3, "ball": 2, "healthy": 1}
    assert [r.row for r in sample] == sorted(r.row for r in sample)  # manifest order


def test_the_seed_decides_the_draw() -> None:
    records = _records({"outer": 50, "inner": 50})
    first = stratified_sample(records, 10, seed=1)
    assert stratified_sample(records, 10, seed=1) == first
    assert stratified_sample(records, 10, seed=2) != first


def test_a_sample_larger_than_the_dataset_is_all_of_it_and_zero_is_refused() -> None:
    records = _records({"outer": 3, "inner": 2})
    assert list(stratified_sample(records, 50)) == records
    with pytest.raises(ValueError, match="sample size"):
        stratified_sample(records, 0)


def test_cwru_sample_is_stratified(cwru_dir) -> None:  # type: ignore[no-untyped-def]
    from service.evaluation.dataset import read_dataset

    records = read_dataset(cwru_dir).records
    counts = Counter(r.label for r in records)
    sample = Counter(r.label for r in stratified_sample(records, 20, seed=5))
    assert sum(sample.values()) == 20 and set(sample) == set(counts)
    for label, count in counts.items():
        assert abs(sample[label] - 20 * count / len(records)) <= 1.0, label
