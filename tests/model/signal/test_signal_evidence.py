"""Evidence search: false-alarm control on noise, combs found, shaft lines ignored."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from bcm_synthetic import impulse_train_record

from model.errors import ParameterError
from model.signal import averaged_ses, normalise_ses, search_family
from model.signal._filterbank import band_envelope, record_spectrum
from model.signal.evidence import (
    FALSE_ALARM_PROBABILITY,
    ROBUST_P,
    gamma_logsf,
    robust_log10_p,
)

FS = 12_000.0
FR = 30.0


def _nses(x: np.ndarray, band=(2000.0, 4000.0), segment_s: float = 32 / FR):
    env = band_envelope(record_spectrum(x, FS), band)
    return normalise_ses(averaged_ses(env, segment_s=segment_s), max_frequency_hz=700.0)


def test_normalised_noise_has_unit_mean_and_known_dof(rng: np.random.Generator) -> None:
    nses = _nses(rng.standard_normal(int(FS * 10)))
    assert np.mean(nses.ratio[5:]) == pytest.approx(1.0, abs=0.1)
    # Variance of chi2(dof)/dof is 2/dof.
    assert np.var(nses.ratio[5:]) == pytest.approx(2.0 / nses.dof, rel=0.5)


def test_false_alarm_rate_on_noise_is_controlled(rng: np.random.Generator) -> None:
    n_trials = 40
    alarms = 0
    for _ in range(n_trials):
        nses = _nses(rng.standard_normal(int(FS * 10)))
        ev = search_family(
            nses,
            family="inner",
            fault_hz=5.4152 * FR,
            shaft_speed_hz=FR,
            modulation_hz=FR,
            n_sidebands=1,
        )
        alarms += ev.significant
    # Expected 40 * 1e-3 = 0.04; two alarms would have probability < 1e-3.
    assert alarms <= 1


def test_comb_with_slip_is_found_within_one_bin(rng: np.random.Generator) -> None:
    bpfo = 3.5848 * FR * 0.985  # 1.5 % slip
    x = impulse_train_record(rng, fs_hz=FS, duration_s=10.0, rate_hz=bpfo, snr_db=-12.0)
    nses = _nses(x)
    ev = search_family(nses, family="outer", fault_hz=3.5848 * FR, shaft_speed_hz=FR)
    assert ev.significant and ev.log10_p < np.log10(FALSE_ALARM_PROBABILITY)
    for line in ev.harmonics:
        assert abs(line.found_hz - line.harmonic * bpfo) <= nses.resolution_hz
        assert line.snr_db > 3.0
    assert robust_log10_p(ev) < 0.0


def test_robustness_removes_the_strongest_term_not_a_stronger_peak_beside_it(
    rng: np.random.Generator,
) -> None:
    # A comb term one bin beside a strong line (a shaft harmonic's flank, the line of
    # another slip position): its reported peak is searched +/- 1 bin and outweighs the
    # term, while the comb's other terms stand 15-17 dB out. Removing the peak took the
    # whole statistic away; removing the term leaves the rest significant.
    nses = _nses(rng.standard_normal(int(FS * 10)))
    ev = search_family(nses, family="outer", fault_hz=3.5848 * FR, shaft_speed_hz=FR)
    terms = [140.0, 50.0, 40.0]
    lines = tuple(
        replace(h, snr_db=10 * np.log10(300.0 if h.harmonic == 1 else r))
        for h, r in zip(ev.harmonics, terms, strict=False)
    )
    n = len(terms)

    def evidence(statistic: float):  # type: ignore[no-untyped-def]
        # log10_p as the comb search gives it (scores: Gamma(n, 1) under noise), for
        # 1000 slip positions searched.
        log_sf = gamma_logsf(statistic, float(n), 1.0) + np.log(1000.0)
        return replace(
            ev,
            harmonics=lines,
            n_terms=n,
            statistic=statistic,
            term_scores=tuple(terms),
            log10_p=min(0.0, log_sf / np.log(10.0)),
        )

    assert robust_log10_p(evidence(sum(terms))) < np.log10(ROBUST_P)
    # The same comb without its other terms rests on one line.
    assert robust_log10_p(evidence(terms[0] + n - 1.0)) > np.log10(ROBUST_P)


def test_lines_on_shaft_harmonics_do_not_count(rng: np.random.Generator) -> None:
    # Impacts at exactly 3 f_r look like a 6203 outer race (BPFO = 3.053 f_r,
    # within 2 % slip) but every line sits on a shaft harmonic.
    x = impulse_train_record(rng, fs_hz=FS, duration_s=10.0, rate_hz=3 * FR, snr_db=-5.0, jitter=0)
    ev = search_family(_nses(x), family="outer", fault_hz=3.053 * FR, shaft_speed_hz=FR)
    assert not ev.significant
    # What is left off the shaft harmonics is at most one line (the skirt of one).
    assert ev.n_hits <= 1


def test_inner_sidebands_are_reported(rng: np.random.Generator) -> None:
    bpfi = 5.4152 * FR
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=bpfi,
        snr_db=-10.0,
        modulation_hz=FR,
        modulation_depth=0.9,
    )
    ev = search_family(
        _nses(x),
        family="inner",
        fault_hz=bpfi,
        shaft_speed_hz=FR,
        modulation_hz=FR,
        n_sidebands=1,
    )
    assert ev.significant
    sb = ev.sideband_amplitudes()
    assert sb.shape == (3, 2)
    assert all(s.snr_db > 3.0 for s in ev.harmonics[0].sidebands)
    assert ev.snr_db().shape == (3,) and ev.amplitudes().shape == (3,)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"family": "cage"}, "family"),
        ({"fault_hz": -1.0}, "fault_hz"),
        ({"shaft_speed_hz": 0.0}, "shaft_speed_hz"),
        ({"slip_tolerance": 0.5}, "slip_tolerance"),
        ({"n_harmonics": 0}, "n_harmonics"),
        ({"modulation_hz": -3.0}, "modulation_hz"),
    ],
)
def test_search_family_rejects_bad_arguments(
    rng: np.random.Generator, kwargs: dict, match: str
) -> None:
    args = {"family": "outer", "fault_hz": 100.0, "shaft_speed_hz": FR} | kwargs
    with pytest.raises(ParameterError, match=match):
        search_family(_nses(rng.standard_normal(24_000)), **args)
