"""Fast kurtogram and band selection: the resonance is found, the pitfalls are guarded."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import impulse_train_record

from model.errors import ParameterError
from model.signal.bandselect import FamilySpec, select_bands
from model.signal.kurtogram import fast_kurtogram, tree_bands

FS = 12_000.0


def test_tree_has_one_third_binary_levels() -> None:
    bands = list(tree_bands(FS, min_bandwidth_hz=1000.0))
    levels = sorted({b[0] for b in bands})
    assert levels == [0.0, 1.0, 1.6, 2.0, 2.6]
    widths = {lv: hi - lo for lv, lo, hi in bands}
    assert widths[1.6] == pytest.approx(2000.0) and widths[2.6] == pytest.approx(1000.0)


@pytest.mark.parametrize("resonance_hz", [2500.0, 3600.0])
def test_kurtogram_finds_resonance_band(rng: np.random.Generator, resonance_hz: float) -> None:
    x = impulse_train_record(
        rng, fs_hz=FS, duration_s=4.0, rate_hz=107.0, snr_db=-6.0, resonance_hz=resonance_hz
    )
    kg = fast_kurtogram(x, fs_hz=FS, min_bandwidth_hz=500.0)
    lo, hi = kg.best_band_hz
    assert lo <= resonance_hz <= hi
    assert hi - lo < FS / 2


def test_single_burst_does_not_win_the_kurtogram(rng: np.random.Generator) -> None:
    # A periodic fault ringing 3 kHz plus one large burst ringing 5 kHz.
    x = impulse_train_record(rng, fs_hz=FS, duration_s=4.0, rate_hz=107.0, snr_db=-6.0)
    t = np.arange(600) / FS
    burst = 40 * x.std() * np.exp(-300 * t) * np.sin(2 * np.pi * 5200 * t)
    x[20_000:20_600] += burst
    lo, hi = fast_kurtogram(x, fs_hz=FS, min_bandwidth_hz=500.0).best_band_hz
    assert lo <= 3000.0 <= hi


def test_edge_transient_does_not_win_the_kurtogram(rng: np.random.Generator) -> None:
    # A step between the record's end and start (a DC offset ramp) is an edge
    # transient for a circular filter; plain noise must stay near kurtosis 0.
    x = rng.standard_normal(48_000) + np.linspace(0, 20, 48_000)
    kg = fast_kurtogram(x, fs_hz=FS, min_bandwidth_hz=500.0)
    assert np.max(kg.kurtosis) < 0.5


def test_narrowest_band_respects_minimum(rng: np.random.Generator) -> None:
    kg = fast_kurtogram(rng.standard_normal(24_000), fs_hz=FS, min_bandwidth_hz=700.0)
    assert np.min(kg.band_hi_hz - kg.band_lo_hz) >= 700.0


def test_band_selection_by_periodicity_picks_fault_band(rng: np.random.Generator) -> None:
    fr = 30.0
    bpfo = 3.5848 * fr
    x = impulse_train_record(
        rng, fs_hz=FS, duration_s=10.0, rate_hz=bpfo, snr_db=-15.0, resonance_hz=3300.0
    )
    scan = select_bands(x, fs_hz=FS, families=[FamilySpec("outer", bpfo)], shaft_speed_hz=fr)
    ev = scan.evidence["outer"]
    assert ev.significant
    assert ev.band_hz[0] <= 3300.0 <= ev.band_hz[1]
    assert abs(ev.found_fault_hz - bpfo) < 0.01 * bpfo


def test_kurtogram_rejects_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="fs_hz"):
        fast_kurtogram(np.ones(1000), fs_hz=0.0)
    with pytest.raises(ParameterError, match="max_level"):
        fast_kurtogram(np.ones(1000), fs_hz=FS, max_level=20)
    with pytest.raises(ParameterError, match="min_bandwidth_hz"):
        fast_kurtogram(np.ones(1000), fs_hz=FS, min_bandwidth_hz=1e6)
    with pytest.raises(ParameterError, match="families"):
        select_bands(np.ones(1000), fs_hz=FS, families=[], shaft_speed_hz=30.0)
