"""Size estimates and intervals from the signature posterior."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sig_records import evidence_of, simulated_records

from model.bearing import get_bearing
from model.diagnosis.match import HypothesisMatch, score_signatures
from model.diagnosis.signatures import DEFAULT_SIZES_MM, build_signature_library
from model.diagnosis.sizing import SizeEstimate, estimate_size
from model.errors import ParameterError

SHAFT_HZ = 29.95
FS_HZ = 48_000.0
TRUE_SIZES_MM = (0.14, 0.25, 0.4, 0.7, 1.1, 1.6, 2.2)


def _entry(posterior: list[float], hypothesis: str = "outer") -> HypothesisMatch:
    return HypothesisMatch(
        hypothesis=hypothesis,
        score=0.9,
        fit=0.9,
        presence=1.0,
        n_residuals=6,
        best_size_mm=DEFAULT_SIZES_MM[int(np.argmax(posterior))],
        best_load_n=230.0,
        sizes_mm=DEFAULT_SIZES_MM,
        posterior=tuple(posterior),
    )


def test_posterior_on_one_size_gives_that_size_and_a_narrow_interval() -> None:
    i = DEFAULT_SIZES_MM.index(0.4)
    post = [0.0] * len(DEFAULT_SIZES_MM)
    post[i] = 1.0
    est = estimate_size(_entry(post))
    assert est.size_mm == pytest.approx(0.4, rel=1e-9)
    low, high = est.interval_mm
    assert 0.28 < low < 0.4 < high < 0.56
    assert est.informative


def test_flat_posterior_gives_the_prior_interval_and_says_so() -> None:
    est = estimate_size(_entry([1.0] * len(DEFAULT_SIZES_MM)))
    low, high = est.interval_mm
    assert low < 0.15 and high > 2.0
    # Median of a log-uniform prior over the grid: the geometric mid-range.
    assert est.size_mm == pytest.approx(math.sqrt(0.1 * 3.0), rel=0.05)
    assert not est.informative
    assert "barely constrains" in est.note


def test_interval_widens_with_the_requested_probability() -> None:
    post = list(np.exp(-0.5 * (np.arange(len(DEFAULT_SIZES_MM)) - 5.0) ** 2))
    narrow = estimate_size(_entry(post), probability=0.5)
    wide = estimate_size(_entry(post), probability=0.95)
    assert wide.interval_mm[0] < narrow.interval_mm[0] < narrow.interval_mm[1]
    assert narrow.interval_mm[1] < wide.interval_mm[1]


@pytest.fixture(scope="module")
def geometry():  # type: ignore[no-untyped-def]
    return get_bearing("6205-2RS JEM SKF")


@pytest.mark.slow
@pytest.mark.parametrize("race", ["outer", "inner"])
def test_simulated_defect_size_lies_within_its_interval_across_the_grid(geometry, race) -> None:
    rng = np.random.default_rng(7)
    library = build_signature_library(geometry, shaft_speed_hz=SHAFT_HZ)
    xs = simulated_records(
        geometry,
        [(race, s) for s in TRUE_SIZES_MM],
        shaft_speed_hz=SHAFT_HZ,
        load_n=230.0,
        fs_hz=FS_HZ,
    )
    covered = 0
    for size, x in zip(TRUE_SIZES_MM, xs, strict=True):
        evidence = evidence_of(
            x, geometry, shaft_speed_hz=SHAFT_HZ, fs_hz=FS_HZ, snr_db=0.0, rng=rng
        )
        est = estimate_size(score_signatures(evidence, library), hypothesis=race)
        assert isinstance(est, SizeEstimate)
        low, high = est.interval_mm
        assert low <= est.size_mm <= high
        assert ("BPFO" if race == "outer" else "BPFI") in est.note
        covered += low <= size <= high
        if 0.2 <= size <= 1.6:
            # Away from the grid ends even a prior-like interval must hold the truth.
            assert low <= size <= high, (race, size, est)
    # An 80 % interval: at least 70 % of a spread of sizes covered.
    assert covered >= 0.7 * len(TRUE_SIZES_MM)


def test_to_dict_is_json_safe() -> None:
    import json

    est = estimate_size(_entry([1.0] * len(DEFAULT_SIZES_MM)))
    back = json.loads(json.dumps(est.to_dict()))
    assert back["interval_mm"] == list(est.interval_mm)


def test_rejects_invalid_arguments() -> None:
    entry = _entry([1.0] * len(DEFAULT_SIZES_MM))
    with pytest.raises(ParameterError, match="probability"):
        estimate_size(entry, probability=1.0)
    with pytest.raises(ParameterError, match="probability"):
        estimate_size(entry, probability=0.0)
    with pytest.raises(ParameterError, match="hypothesis"):
        estimate_size(entry, hypothesis="inner")
    with pytest.raises(ParameterError, match="match"):
        estimate_size({"outer": entry})  # type: ignore[arg-type]

    from model.diagnosis.match import MatchResult

    result = MatchResult(matches={"outer": entry})
    with pytest.raises(ParameterError, match="hypothesis"):
        estimate_size(result)
    with pytest.raises(ParameterError, match="hypothesis"):
        estimate_size(result, hypothesis="cage")
    with pytest.raises(ParameterError, match="inner"):
        estimate_size(result, hypothesis="inner")


def _entry_exit(detected: bool, size_mm: float = 2.5):  # type: ignore[no-untyped-def]
    from model.diagnosis.entry_exit import EntryExitEstimate

    return EntryExitEstimate(
        detected=detected,
        size_mm=size_mm,
        interval_mm=(size_mm - 0.4, size_mm + 0.4),
        dt_s=size_mm * 1e-3 / 3.5,
        dt_interval_s=(0.0, 1.0),
        rolling_speed_m_s=1.75,
        resolution_s=6e-4,
        p_value=1e-6 if detected else 0.3,
        n_passes=200,
        band_hz=(1000.0, 5400.0),
        note="entry-exit note",
    )


def test_combine_uses_a_detected_entry_exit_and_falls_back_otherwise() -> None:
    from model.diagnosis.sizing import combine_with_entry_exit

    signature = estimate_size(_entry([1.0] * len(DEFAULT_SIZES_MM)))
    used = combine_with_entry_exit(signature, _entry_exit(True, 2.5))
    assert used.size_mm == 2.5 and used.interval_mm == (2.1, 2.9)
    assert used.informative and used.note.startswith("Entry-to-exit")
    assert used.hypothesis == signature.hypothesis
    kept = combine_with_entry_exit(signature, _entry_exit(False, 2.5))
    assert kept.size_mm == signature.size_mm and kept.interval_mm == signature.interval_mm
    assert kept.informative == signature.informative
    assert "Entry-to-exit not used: entry-exit note" in kept.note
    nan = combine_with_entry_exit(signature, _entry_exit(True, float("nan")))
    assert nan.size_mm == signature.size_mm


def test_combine_rejects_wrong_types() -> None:
    from model.diagnosis.sizing import combine_with_entry_exit

    signature = estimate_size(_entry([1.0] * len(DEFAULT_SIZES_MM)))
    with pytest.raises(ParameterError, match="signature"):
        combine_with_entry_exit({"size_mm": 1.0}, _entry_exit(True))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="entry_exit"):
        combine_with_entry_exit(signature, None)  # type: ignore[arg-type]
