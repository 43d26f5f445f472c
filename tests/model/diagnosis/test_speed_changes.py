"""A shaft whose speed changes during the record: tracked in angle, read as the fault.

The README's table of simulated records (6205 at 25.6 kHz, 10 s around 25 Hz, a linear
speed change, impact trains at -5 dB and shaft harmonics, six records a case) comes
from ``_record``; these tests hold its counts.
"""

from __future__ import annotations

import numpy as np
import pytest

from model.bearing import fault_frequencies, get_bearing
from model.diagnosis.calibration import _ring
from model.diagnosis.classify import _diagnose

pytestmark = pytest.mark.slow

FS = 25_600.0
DURATION_S = 10.0
SPEED_HZ = 25.0
BEARING = "6205-2RS JEM SKF"
RECORDS = 6
LABELS = ("healthy", "outer", "inner")


def _record(change: float, label: str, seed: int) -> np.ndarray:
    """Noise, five shaft harmonics and (unless healthy) a race defect struck at its
    order of shaft angle, the speed moving linearly by ``change`` around SPEED_HZ."""
    rng = np.random.default_rng([5, seed, round(change * 1000), LABELS.index(label)])
    n = int(FS * DURATION_S)
    t = np.arange(n) / FS
    speed = SPEED_HZ * (1 + change * (t / DURATION_S - 0.5))
    angle = 2 * np.pi * np.cumsum(speed) / FS
    x = rng.standard_normal(n)
    if label != "healthy":
        ff = fault_frequencies(get_bearing(BEARING), shaft_speed_hz=1.0)
        order = ff.bpfo_hz if label == "outer" else ff.bpfi_hz
        strikes = 2 * np.pi * np.arange(1, int(angle[-1] / (2 * np.pi) * order)) / order
        at = np.interp(strikes, angle, t)
        at = at + rng.normal(0.0, 0.005 / (order * SPEED_HZ), at.size)
        amp = np.ones(at.size)
        if label == "inner":  # through the load zone once a turn
            amp = 1 + 0.7 * np.cos(np.interp(at, t, angle))
        impacts = np.zeros(n)
        np.add.at(impacts, np.clip(np.rint(at * FS).astype(int), 0, n - 1), amp)
        ring = _ring(rng, FS, 6000.0, n)
        y = np.convolve(impacts, ring)[:n]
        x = x + y * np.sqrt(10 ** (-5 / 10) / np.mean(y**2))
    for m in range(1, 6):
        x = x + 0.3 / m * np.sin(m * angle + rng.uniform(0, 6))
    return x.astype(np.float32)


def _diagnosed(change: float, label: str, *, tracking: bool = True) -> list[tuple[str, bool]]:
    out = []
    for seed in range(RECORDS):
        d = _diagnose(
            _record(change, label, seed),
            fs_hz=FS,
            geometry=get_bearing(BEARING),
            shaft_speed_hz=SPEED_HZ,
            load_n=None,
            model_matching=False,
            signature_store=None,
            order_tracking=tracking,
        )
        out.append((d.verdict, "order_tracked" in d.quality.flags))
    return out


@pytest.mark.parametrize("change", [0.1, 0.2, 0.3])
@pytest.mark.parametrize("label", ["outer", "inner"])
def test_a_fault_on_a_changing_speed_is_found_in_shaft_angle(change: float, label: str) -> None:
    got = _diagnosed(change, label)
    assert sum(verdict == label for verdict, _ in got) >= RECORDS - 1, got
    assert sum(tracked for _, tracked in got) >= RECORDS - 1, got


@pytest.mark.parametrize("change", [0.1, 0.2, 0.3, 0.5])
def test_a_healthy_machine_on_a_changing_speed_gets_no_fault_call(change: float) -> None:
    got = _diagnosed(change, "healthy")
    assert all(verdict in ("healthy", "no_call") for verdict, _ in got), got


def test_read_as_steady_the_smeared_faults_are_missed() -> None:
    # What the tracking is for: the same 20 % records, not resampled.
    for label in ("outer", "inner"):
        got = _diagnosed(0.2, label, tracking=False)
        assert sum(verdict == label for verdict, _ in got) <= 1, got
