"""Known answers on the set-ups of other test rigs: rates, lengths and bearings unlike CWRU's.

Synthetic impulse trains (``bcm_synthetic``) ringing a 3.5 kHz resonance, 6 dB below the
noise, with shaft lines at 1-3 f_r, and the nominal speed 3 % high. The rigs' published
set-ups: sampling rate, record length, shaft speed and bearing geometry. Nothing here is
their data.
"""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import impulse_train_record

from model.bearing import BearingGeometry, fault_frequencies, get_bearing
from model.diagnosis import diagnose

_INCH = 0.0254
# name: (geometry, fs_hz, duration_s, shaft_hz)
RIGS = {
    # MFPT fault data: NICE bearing, 48,828 Hz, 3 s, 25 Hz.
    "mfpt": (
        BearingGeometry(
            name="NICE", n_balls=8, ball_diameter_m=0.235 * _INCH, pitch_diameter_m=1.245 * _INCH
        ),
        48_828.0,
        3.0,
        25.0,
    ),
    # Paderborn: 6203, 64 kHz, 4 s, 1500 rpm.
    "paderborn": (
        BearingGeometry(name="6203", n_balls=8, ball_diameter_m=6.75e-3, pitch_diameter_m=28.55e-3),
        64_000.0,
        4.0,
        25.0,
    ),
    # XJTU-SY: LDK UER204, 25.6 kHz, 1.28 s snapshots, 2100 rpm.
    "xjtu": (
        BearingGeometry(
            name="UER204", n_balls=8, ball_diameter_m=7.92e-3, pitch_diameter_m=34.55e-3
        ),
        25_600.0,
        1.28,
        35.0,
    ),
    # IMS: ZA-2115, 20,480 Hz, 1 s snapshots, 2000 rpm.
    "ims": (get_bearing("ZA-2115 Rexnord"), 20_480.0, 1.0, 2000.0 / 60.0),
}
SEEDS = range(3)


def _record(rig: str, family: str, seed: int, snr_db: float = -6.0) -> tuple[np.ndarray, float]:
    geometry, fs, duration, fr = RIGS[rig]
    ff = fault_frequencies(geometry, shaft_speed_hz=fr)
    rate = {"outer": ff.bpfo_hz * 0.99, "inner": ff.bpfi_hz * 1.005}.get(family, ff.bpfo_hz)
    x = impulse_train_record(
        np.random.default_rng(seed),
        fs_hz=fs,
        duration_s=duration,
        rate_hz=rate,
        snr_db=-80.0 if family == "healthy" else snr_db,
        resonance_hz=3500.0,
        modulation_hz=fr if family == "inner" else 0.0,
        modulation_depth=0.8,
        jitter=0.01,
    )
    t = np.arange(x.size) / fs
    shaft = ((1, 0.4), (2, 0.2), (3, 0.1))
    return x + x.std() * sum(a * np.sin(2 * np.pi * h * fr * t + h) for h, a in shaft), fs


def _verdicts(rig: str, family: str) -> list[str]:
    geometry, _fs, _duration, fr = RIGS[rig]
    out = []
    for seed in SEEDS:
        x, fs = _record(rig, family, seed)
        d = diagnose(x, fs_hz=fs, geometry=geometry, shaft_speed_hz=fr * 1.03, model_matching=False)
        out.append(d.verdict)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("family", ["outer", "inner", "healthy"])
@pytest.mark.parametrize("rig", ["mfpt", "paderborn", "xjtu"])
def test_other_rigs_set_ups_are_diagnosed(rig: str, family: str) -> None:
    # Never another fault family. BPFI = 4.95 f_r on the 6203 and the UER204 lies
    # within a bin of 5 f_r in 1.3-4 s, where the record cannot tell the inner race's
    # lines from the shaft's: those records may read no_call or healthy (a known limit).
    verdicts = _verdicts(rig, family)
    assert not set(verdicts) & ({"outer", "inner", "ball"} - {family})
    if family == "inner" and rig in ("paderborn", "xjtu"):
        return
    assert set(verdicts) <= {family, "no_call"}
    assert verdicts.count(family) >= 2


@pytest.mark.slow
def test_ims_set_up_stays_healthy() -> None:
    assert _verdicts("ims", "healthy") == ["healthy"] * len(SEEDS)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason=(
        "known limit: on the ZA-2115 BPFO = 7.09 f_r and BPFI = 8.91 f_r, each within "
        "one 4 Hz bin of a shaft harmonic in a 1 s record, so their first harmonic is "
        "not counted; at -6 dB 2 of 5 outer and 4 of 5 inner records are found"
    ),
)
@pytest.mark.parametrize("family", ["outer", "inner"])
def test_ims_set_up_faults_are_diagnosed(family: str) -> None:
    assert _verdicts("ims", family) == [family] * len(SEEDS)


@pytest.mark.slow
def test_ims_inner_race_lines_on_the_ball_comb_are_not_a_ball_fault() -> None:
    # ZA-2115: BPFI - f_r, BPFI and 2 BPFI - f_r fall within a bin of 2 x BSF - FTF,
    # 2 x BSF + FTF and 4 x BSF; with BPFI's first harmonic lost to 9 f_r, a strong
    # inner-race record (+6 dB) was called ball at p ~ 1e-58.
    geometry, _fs, _duration, fr = RIGS["ims"]
    x, fs = _record("ims", "inner", seed=0, snr_db=6.0)
    d = diagnose(x, fs_hz=fs, geometry=geometry, shaft_speed_hz=fr * 1.03, model_matching=False)
    assert d.verdict in ("inner", "no_call")
    assert not any(e.family == "ball" for e in d.evidence)
