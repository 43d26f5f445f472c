"""Matching measured evidence against simulated signatures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sig_records import evidence_of, simulated_records

from model.bearing import fault_frequencies, get_bearing
from model.diagnosis.match import MatchResult, score_signatures
from model.diagnosis.signatures import build_signature_library
from model.errors import ParameterError
from model.signal.evidence import FamilyEvidence, HarmonicLine, Sideband

SHAFT_HZ = 29.95
LOAD_N = 230.0
FS_HZ = 48_000.0


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20100523)


@pytest.fixture(scope="module")
def geometry():  # type: ignore[no-untyped-def]
    return get_bearing("6205-2RS JEM SKF")


@pytest.fixture(scope="module")
def library(geometry):  # type: ignore[no-untyped-def]
    # Load unknown to the matcher, as on most machines.
    return build_signature_library(geometry, shaft_speed_hz=SHAFT_HZ)


@pytest.fixture(scope="module")
def records(geometry):  # type: ignore[no-untyped-def]
    defects = [("outer", 0.4), ("inner", 0.4), ("ball", 0.4)]
    xs = simulated_records(geometry, defects, shaft_speed_hz=SHAFT_HZ, load_n=LOAD_N, fs_hz=FS_HZ)
    return dict(zip([d[0] for d in defects], xs, strict=True))


@pytest.mark.parametrize("snr_db", [0.0, -10.0])
@pytest.mark.parametrize("truth", ["outer", "inner", "ball"])
def test_simulated_defect_scores_its_own_hypothesis_highest(
    geometry, library, records, rng, truth, snr_db
) -> None:
    evidence = evidence_of(
        records[truth], geometry, shaft_speed_hz=SHAFT_HZ, fs_hz=FS_HZ, snr_db=snr_db, rng=rng
    )
    result = score_signatures(evidence, library)
    scores = result.scores
    assert set(scores) == {"outer", "inner", "ball"}
    assert all(0.0 <= v <= 1.0 for v in scores.values())
    others = [v for h, v in scores.items() if h != truth]
    assert scores[truth] > 0.5
    # By the margin the decision asks of model matching to settle a contradiction.
    assert scores[truth] >= 2.0 * max(others)
    assert result.best_sizes_mm[truth] in library.sizes_mm


def test_noise_alone_scores_every_hypothesis_low(geometry, library, rng) -> None:
    noise = rng.standard_normal(int(2 * FS_HZ))
    evidence = evidence_of(
        noise, geometry, shaft_speed_hz=SHAFT_HZ, fs_hz=FS_HZ, snr_db=60, rng=rng
    )
    scores = score_signatures(evidence, library).scores
    assert max(scores.values()) < 0.1


def _synthetic_inner(geometry, sideband_db: float) -> FamilyEvidence:  # type: ignore[no-untyped-def]
    """Inner-race evidence: flat harmonics at 20 dB SNR, +/- f_r sidebands at sideband_db."""
    ff = fault_frequencies(geometry, shaft_speed_hz=SHAFT_HZ)
    floor = 1.0
    lines = []
    for k in range(1, 5):
        carrier = floor * 10 ** (20 / 10)
        side = floor + (carrier - floor) * 10 ** (sideband_db / 10)
        sbs = tuple(
            Sideband(m, SHAFT_HZ, k * ff.bpfi_hz + m * SHAFT_HZ, side, 10 * np.log10(side / floor))
            for m in (-1, 1)
        )
        lines.append(HarmonicLine(k, k * ff.bpfi_hz, k * ff.bpfi_hz, carrier, 20.0, False, sbs))
    values = dict(
        family="inner",
        fault_hz=ff.bpfi_hz,
        found_fault_hz=ff.bpfi_hz,
        modulation_hz=SHAFT_HZ,
        band_hz=(2000.0, 5000.0),
        harmonics=tuple(lines),
        statistic=500.0,
        n_terms=12,
        dof=30.0,
        log10_p=-50.0,
        significant=True,
        n_hits=12,
    )
    # Only the fields this version of the evidence contract has.
    names = {f.name for f in dataclasses.fields(FamilyEvidence)}
    return FamilyEvidence(**{k: v for k, v in values.items() if k in names})


def test_inner_race_fit_needs_the_load_zone_sidebands(geometry, library) -> None:
    # The simulator predicts sidebands about 1 dB below the carriers for an
    # inner-race defect; an unmodulated train at BPFI contradicts it.
    modulated = score_signatures({"inner": _synthetic_inner(geometry, -1.0)}, library)
    unmodulated = score_signatures({"inner": _synthetic_inner(geometry, -30.0)}, library)
    assert modulated.matches["inner"].fit > 0.9
    assert unmodulated.matches["inner"].fit < 0.5 * modulated.matches["inner"].fit


def test_missing_family_scores_zero_and_posterior_stays_the_prior(geometry, library) -> None:
    result = score_signatures({"inner": _synthetic_inner(geometry, -1.0)}, library)
    assert result.scores["outer"] == 0.0
    assert result.best_sizes_mm["outer"] is None
    post = result.matches["outer"].posterior
    assert post == pytest.approx([1 / len(post)] * len(post))


def test_result_is_json_safe(geometry, library) -> None:
    import json

    result = score_signatures({"inner": _synthetic_inner(geometry, -1.0)}, library)
    assert isinstance(result, MatchResult)
    back = json.loads(json.dumps(result.to_dict()))
    assert back["inner"]["score"] == pytest.approx(result.scores["inner"])
    assert sum(back["inner"]["posterior"]) == pytest.approx(1.0)


def test_rejects_invalid_arguments(geometry, library) -> None:
    with pytest.raises(ParameterError, match="library"):
        score_signatures({}, {"outer": []})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="evidence"):
        score_signatures([1, 2], library)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="family"):
        score_signatures({"cage": _synthetic_inner(geometry, -1.0)}, library)
    with pytest.raises(ParameterError, match="FamilyEvidence"):
        score_signatures({"inner": 3.0}, library)


def _synthetic_outer(geometry) -> FamilyEvidence:  # type: ignore[no-untyped-def]
    """Outer-race evidence: three flat harmonics at BPFO, 20 dB SNR."""
    ff = fault_frequencies(geometry, shaft_speed_hz=SHAFT_HZ)
    lines = tuple(
        HarmonicLine(k, k * ff.bpfo_hz, k * ff.bpfo_hz, 100.0, 20.0, False) for k in (1, 2, 3)
    )
    values = dict(
        family="outer",
        fault_hz=ff.bpfo_hz,
        found_fault_hz=ff.bpfo_hz,
        modulation_hz=0.0,
        band_hz=(2000.0, 5000.0),
        harmonics=lines,
        statistic=300.0,
        n_terms=3,
        dof=30.0,
        log10_p=-50.0,
        significant=True,
        n_hits=3,
    )
    names = {f.name for f in dataclasses.fields(FamilyEvidence)}
    return FamilyEvidence(**{k: v for k, v in values.items() if k in names})


def test_lines_another_hypothesis_leaves_unexplained_count_against_it(geometry, library) -> None:
    outer_only = score_signatures({"outer": _synthetic_outer(geometry)}, library)
    both = score_signatures(
        {"outer": _synthetic_outer(geometry), "inner": _synthetic_inner(geometry, -1.0)},
        library,
    )
    # BPFI and its sidebands are not on the BPFO comb: the outer fit must drop.
    assert outer_only.matches["outer"].fit > 0.9
    assert both.matches["outer"].fit < 0.5 * outer_only.matches["outer"].fit
    # The size posterior does not depend on those lines.
    assert both.matches["outer"].posterior == pytest.approx(outer_only.matches["outer"].posterior)
