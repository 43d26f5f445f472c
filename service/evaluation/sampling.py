"""A stratified sample of a dataset's records: each label keeps its share.

``--limit N`` takes the first N manifest rows, which on a manifest sorted by label is one
class only. ``stratified_sample`` allocates ``n`` over the labels in proportion to their
counts (largest remainders; every label gets one first while ``n`` allows), draws within
each label with a seeded generator, and keeps the manifest order.
"""

from __future__ import annotations

import random
from collections import defaultdict
from collections.abc import Sequence

from service.evaluation.dataset import RecordSpec


def _allocation(counts: dict[str, int], n: int) -> dict[str, int]:
    labels = sorted(counts)
    if n >= sum(counts.values()):
        return dict(counts)
    share = {label: 0 for label in labels}
    if n >= len(labels):  # every class is seen
        share = {label: 1 for label in labels}
    rest = n - sum(share.values())
    spare = {label: counts[label] - share[label] for label in labels}
    total = sum(spare.values())
    quotas = {label: rest * spare[label] / total for label in labels}
    for label in labels:
        share[label] += int(quotas[label])
    left = n - sum(share.values())
    by_remainder = sorted(labels, key=lambda lb: (-(quotas[lb] - int(quotas[lb])), lb))
    for label in by_remainder[:left]:
        share[label] += 1
    return share


def stratified_sample(
    records: Sequence[RecordSpec], n: int, *, seed: int = 0
) -> tuple[RecordSpec, ...]:
    """``n`` of ``records`` (all when there are fewer), stratified by label, in order."""
    if n < 1:
        raise ValueError(f"sample size must be >= 1, got {n}")
    by_label: dict[str, list[int]] = defaultdict(list)
    for index, spec in enumerate(records):
        by_label[spec.label].append(index)
    share = _allocation({label: len(rows) for label, rows in by_label.items()}, n)
    rng = random.Random(seed)
    chosen: list[int] = []
    for label in sorted(by_label):
        chosen.extend(rng.sample(by_label[label], share[label]))
    return tuple(records[i] for i in sorted(chosen))
