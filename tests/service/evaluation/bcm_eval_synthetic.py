"""A small labelled dataset in the dataset-directory format: synthetic records.

Each faulty record is an impulse train at the textbook fault frequency (Harris &
Kotzalas 2007, ch. 10, from the geometry of bearings.csv) ringing a 3 kHz resonance,
amplitude-modulated at the shaft rate for an inner-race defect, in white noise;
healthy records are noise with a weak shaft line. The generator does not use the code
under test, and the impulses are strong enough that any working diagnosis finds them.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

BEARING = "6205-2RS JEM SKF"
# (Z, d_mm, D_mm) of the CWRU drive-end bearing (shared/data/cwru/bearings.csv).
BALLS, BALL_MM, PITCH_MM = 9, 7.94, 39.0398
FS_HZ = 12000.0
RPM = 1750.0
DURATION_S = 2.0

# (file, label, fault_size_mm, seed): the expected verdict is the label.
RECORDS = (
    ("healthy_a.npz", "healthy", None, 1),
    ("healthy_b.npz", "healthy", None, 2),
    ("outer_a.npz", "outer", 0.5, 3),
    ("outer_b.npz", "outer", 1.0, 4),
    ("inner_a.npz", "inner", 0.5, 5),
    ("inner_b.npz", "inner", 1.0, 6),
)
MANIFEST_COLUMNS = ("file", "label", "bearing_model", "rpm", "fault_size_mm", "load_hp", "site")


def fault_rate_hz(label: str, shaft_hz: float) -> float:
    ratio = BALL_MM / PITCH_MM
    if label == "outer":
        return 0.5 * BALLS * (1 - ratio) * shaft_hz
    return 0.5 * BALLS * (1 + ratio) * shaft_hz


def record_samples(label: str, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = round(FS_HZ * DURATION_S)
    t = np.arange(n) / FS_HZ
    shaft_hz = RPM / 60.0
    x = 0.3 * np.sin(2 * np.pi * shaft_hz * t) + 0.1 * np.sin(4 * np.pi * shaft_hz * t)
    if label in ("outer", "inner"):
        rate = fault_rate_hz(label, shaft_hz)
        impacts = np.arange(0.0, DURATION_S, 1.0 / rate)
        # 2 % random slip of the impact times, as rolling elements slip (deterministic
        # lines would be removed by pre-whitening, as they should be).
        impacts = impacts + rng.normal(0.0, 0.02 / rate, impacts.size)
        idx = np.rint(impacts * FS_HZ).astype(int)
        idx = idx[(idx >= 0) & (idx < n)]
        amp = np.ones(idx.size)
        if label == "inner":
            amp = 1.0 + 0.5 * np.cos(2 * np.pi * shaft_hz * idx / FS_HZ)
        train = np.zeros(n)
        np.add.at(train, idx, amp)
        tau = np.arange(round(0.008 * FS_HZ)) / FS_HZ
        wn, zeta = 2 * np.pi * 3000.0, 0.03
        ring = np.exp(-zeta * wn * tau) * np.sin(wn * np.sqrt(1 - zeta**2) * tau)
        x = x + 3.0 * np.convolve(train, ring)[:n]
    x = x + rng.normal(0.0, 0.3, n)
    return x.astype(np.float32)


def write_dataset(root: Path, *, rows: tuple = RECORDS, bearings_csv: bool = True) -> Path:
    """Write the records, manifest.csv and bearings.csv under ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    with (root / "manifest.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(MANIFEST_COLUMNS)
        for file, label, size, seed in rows:
            np.savez(root / file, signal=record_samples(label, seed), fs=FS_HZ, rpm=RPM)
            writer.writerow([file, label, BEARING, RPM, "" if size is None else size, 0, "bench"])
    if bearings_csv:
        (root / "bearings.csv").write_text(
            "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg\n"
            f"{BEARING},{BALLS},{BALL_MM},{PITCH_MM},0.0\n"
        )
    return root
