"""Long records: analysed in equal blocks whose envelope spectra are averaged."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import fault_orders_of, impulse_train_record

from model.bearing import get_bearing
from model.diagnosis import diagnose
from model.diagnosis.classify import MAX_BLOCK_SAMPLES
from model.signal._filterbank import record_spectrum
from model.signal.bandselect import FamilySpec, record_blocks, scan_spectrum

FS = 12_000.0
BEARING = "6205-2RS JEM SKF"
RPM = 1800.0


def test_record_blocks_are_equal_consecutive_and_bounded() -> None:
    x = np.arange(1_234_567, dtype=float)
    n_blocks, spectra = record_blocks(x, fs_hz=FS, shaft_speed_hz=30.0, max_samples=500_000)
    blocks = list(spectra)
    assert n_blocks == len(blocks) == 3
    length = x.size // 3
    assert {b.n_samples for b in blocks} == {length}
    # Each block is the FFT of its own slice, in order.
    for i, b in enumerate(blocks):
        ref = record_spectrum(x[i * length : (i + 1) * length], FS)
        np.testing.assert_array_equal(b.bins, ref.bins)


def test_a_block_holds_four_averaging_segments_at_least() -> None:
    # At 1 rev/s the SES segment is 64 s: a 100k-sample cap would leave none to average.
    x = np.zeros(int(FS * 600))
    n_blocks, spectra = record_blocks(x, fs_hz=FS, shaft_speed_hz=1.0, max_samples=100_000)
    first = next(spectra)
    assert first.n_samples >= 4 * 64 * FS
    assert n_blocks == x.size // first.n_samples


def test_pooled_blocks_add_their_degrees_of_freedom(rng) -> None:
    x = rng.standard_normal(int(FS * 40))
    spec = FamilySpec("outer", 107.0, 0.0, 3, 0)
    kwargs = {"families": (spec,), "shaft_speed_hz": 30.0, "slip_tolerance": 0.02}
    whole = scan_spectrum(record_spectrum(x, FS), **kwargs)
    _, blocks = record_blocks(x, fs_hz=FS, shaft_speed_hz=30.0, max_samples=x.size // 2)
    pooled = scan_spectrum(blocks, duration_s=x.size / FS, **kwargs)
    assert pooled.segment_s == whole.segment_s
    dof_whole = whole.evidence["outer"].dof
    dof_pooled = pooled.evidence["outer"].dof
    # Two halves lose only the segment that would have straddled the cut.
    assert dof_whole * 0.8 < dof_pooled <= dof_whole
    # Noise stays noise.
    assert pooled.evidence["outer"].log10_p > -2.0


@pytest.mark.parametrize("family", ["outer", "inner"])
def test_long_record_is_diagnosed_from_all_its_blocks(rng, family: str) -> None:
    fr = RPM / 60.0
    duration_s = 1.2 * MAX_BLOCK_SAMPLES / FS
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=duration_s,
        rate_hz=fault_orders_of(BEARING)[family] * fr * (0.99 if family == "outer" else 1.005),
        snr_db=-15.0,
        modulation_hz=fr if family == "inner" else 0.0,
        modulation_depth=0.8,
        jitter=0.01,
    )
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(BEARING), shaft_speed_hz=RPM / 60.0, model_matching=False
    )
    assert d.verdict == family
    assert any("2 blocks" in note for note in d.notes)


def test_long_noise_record_is_healthy(rng) -> None:
    x = rng.standard_normal(int(2.5 * MAX_BLOCK_SAMPLES))
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(BEARING), shaft_speed_hz=RPM / 60.0, model_matching=False
    )
    assert d.verdict == "healthy"
    assert any("3 blocks" in note for note in d.notes)
