"""Simulated 'measured' records for the signature tests: simulator -> housing -> evidence.

The Hertzian simulator's rigid-rotor acceleration is passed through a housing resonance
the signatures know nothing about (a 2-DOF-free, lightly damped band-pass), noise is
added, and the evidence is extracted with the production path of ``model.signal``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal as ssig

from model.bearing import fault_frequencies
from model.bearing.simulate import Defect, SimulationCase, simulate_batch
from model.signal._filterbank import band_envelope, record_spectrum
from model.signal.envelope import averaged_ses
from model.signal.evidence import FamilyEvidence, normalise_ses, search_family

HOUSING_HZ = 3500.0
HOUSING_DAMPING_RATIO = 0.03
BAND_HZ = (2000.0, 5000.0)


def housing(samples: np.ndarray, fs_hz: float) -> np.ndarray:
    """Response of a single housing mode (force in, acceleration out), unit gain at f_n."""
    w = 2 * math.pi * HOUSING_HZ
    num = [2 * HOUSING_DAMPING_RATIO * w, 0.0]
    den = [1.0, 2 * HOUSING_DAMPING_RATIO * w, w * w]
    b, a = ssig.bilinear(num, den, fs=fs_hz)
    return ssig.lfilter(b, a, samples)


def simulated_records(
    geometry,
    defects: list[tuple[str, float]],
    *,
    shaft_speed_hz: float,
    load_n: float,
    fs_hz: float = 48_000.0,
    duration_s: float = 2.0,
) -> list[np.ndarray]:
    """Housing acceleration of each (race, size_mm) defect, one batched simulation."""
    cases = [
        SimulationCase(
            shaft_speed_hz=shaft_speed_hz,
            load_n=load_n,
            defect=Defect(race=race, length_m=size * 1e-3, depth_m=0.3e-3),  # type: ignore[arg-type]
        )
        for race, size in defects
    ]
    results = simulate_batch(geometry, cases, duration_s=duration_s, fs_hz=fs_hz, transient_s=0.05)
    return [housing(r.acceleration_x - r.acceleration_x.mean(), fs_hz) for r in results]


def evidence_of(
    samples: np.ndarray,
    geometry,
    *,
    shaft_speed_hz: float,
    fs_hz: float,
    snr_db: float,
    rng: np.random.Generator,
    n_harmonics: int = 6,
) -> dict[str, FamilyEvidence]:
    """Evidence of every family in ``samples`` plus white noise at ``snr_db`` (band power)."""
    x = np.asarray(samples, dtype=float)
    signal_power = float(np.mean(x**2))
    noise = rng.standard_normal(x.size) * math.sqrt(signal_power / 10 ** (snr_db / 10))
    spec = record_spectrum(x + noise, fs_hz)
    env = band_envelope(spec, BAND_HZ)
    ses = averaged_ses(env, segment_s=0.25)
    ff = fault_frequencies(geometry, shaft_speed_hz=shaft_speed_hz)
    families = {
        "outer": (ff.bpfo_hz, 0.0),
        "inner": (ff.bpfi_hz, shaft_speed_hz),
        "ball": (2 * ff.bsf_hz, ff.ftf_hz),
    }
    top = max(f for f, _ in families.values()) * (n_harmonics + 1) + shaft_speed_hz
    nses = normalise_ses(ses, max_frequency_hz=top)
    return {
        fam: search_family(
            nses,
            family=fam,
            fault_hz=f,
            shaft_speed_hz=shaft_speed_hz,
            modulation_hz=mod,
            n_harmonics=n_harmonics,
            n_sidebands=1 if mod > 0 else 0,
        )
        for fam, (f, mod) in families.items()
    }
