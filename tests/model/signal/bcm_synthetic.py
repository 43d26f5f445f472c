"""Synthetic bearing records: impulse trains ringing a resonance, in white noise.

The generator is independent of the code under test: fault orders come from the
textbook formulas with the CWRU geometries (bearings.csv), the impulse
response is a damped sinusoid, slip is a random jitter of the impact times.
"""

from __future__ import annotations

import numpy as np

# (Z, d_mm, D_mm) from ../shared/data/cwru/bearings.csv, contact angle 0.
BEARINGS = {
    "6205-2RS JEM SKF": (9, 7.94, 39.0398),
    "6203-2RS JEM SKF": (8, 6.7462, 28.4988),
}


def fault_orders_of(name: str) -> dict[str, float]:
    """Fault frequencies in shaft orders (Harris & Kotzalas 2007, ch. 10)."""
    z, d, pitch = BEARINGS[name]
    g = d / pitch
    return {
        "ftf": 0.5 * (1 - g),
        "outer": 0.5 * z * (1 - g),
        "inner": 0.5 * z * (1 + g),
        "ball": pitch / d * (1 - g * g),  # 2 x BSF
    }


def impulse_train_record(
    rng: np.random.Generator,
    *,
    fs_hz: float,
    duration_s: float,
    rate_hz: float,
    snr_db: float,
    resonance_hz: float = 3000.0,
    damping_ratio: float = 0.05,
    modulation_hz: float = 0.0,
    modulation_depth: float = 0.0,
    jitter: float = 0.005,
) -> np.ndarray:
    """Impacts at ``rate_hz`` (random jitter, share of the period) ringing a resonance.

    ``snr_db`` is the ratio of the impulsive part's power to the white noise's
    power over the whole record and band 0..fs/2.
    """
    n = round(fs_hz * duration_s)
    t_imp = np.arange(0.0, duration_s, 1.0 / rate_hz)
    t_imp = t_imp + rng.normal(0.0, jitter / rate_hz, t_imp.size)
    t_imp = t_imp[(t_imp >= 0) & (t_imp < duration_s)]
    amp = np.ones(t_imp.size)
    if modulation_hz > 0:
        amp = 1.0 + modulation_depth * np.cos(2 * np.pi * modulation_hz * t_imp)
    x = np.zeros(n)
    idx = np.rint(t_imp * fs_hz).astype(int)
    idx = idx[idx < n]
    np.add.at(x, idx, amp[: idx.size])
    wn = 2 * np.pi * resonance_hz
    tt = np.arange(int(fs_hz * 8 / (damping_ratio * resonance_hz))) / fs_hz
    h = np.exp(-damping_ratio * wn * tt) * np.sin(wn * np.sqrt(1 - damping_ratio**2) * tt)
    y = np.convolve(x, h)[:n]
    p_sig = np.mean(y**2)
    noise = rng.standard_normal(n) * np.sqrt(p_sig / 10 ** (snr_db / 10))
    return y + noise


def entry_exit_record(
    rng: np.random.Generator,
    *,
    fs_hz: float,
    duration_s: float,
    rate_hz: float,
    delay_s: float,
    snr_db: float,
    resonance_hz: float = 6000.0,
    damping_ratio: float = 0.1,
    entry_ratio: float = 0.5,
    jitter: float = 0.005,
) -> np.ndarray:
    """Ball passes at ``rate_hz``, each an entry event (a step: the resonance rings in
    quadrature, ``entry_ratio`` of the exit) and ``delay_s`` later an exit impulse.

    ``snr_db`` as in ``impulse_train_record``.
    """
    n = round(fs_hz * duration_s)
    t_pass = np.arange(0.01, duration_s, 1.0 / rate_hz)
    t_pass = t_pass + rng.normal(0.0, jitter / rate_hz, t_pass.size)
    wn = 2 * np.pi * resonance_hz
    wd = wn * np.sqrt(1 - damping_ratio**2)
    n_ring = int(fs_hz * 8 / (damping_ratio * resonance_hz))
    x = np.zeros(n + 2 * n_ring)
    for t_exit in t_pass + delay_s:
        for t0, amp, phase in ((t_exit - delay_s, entry_ratio, np.pi / 2), (t_exit, 1.0, 0.0)):
            i0 = int(np.floor(t0 * fs_hz))
            tt = (np.arange(n_ring) - (t0 * fs_hz - i0)) / fs_hz
            ring = amp * np.exp(-damping_ratio * wn * tt) * np.sin(wd * tt + phase)
            x[i0 : i0 + n_ring] += np.where(tt >= 0.0, ring, 0.0)
    y = x[:n]
    p_sig = np.mean(y**2)
    return y + rng.standard_normal(n) * np.sqrt(p_sig / 10 ** (snr_db / 10))


def ramp_angle(
    *, fs_hz: float, duration_s: float, fr_start_hz: float, fr_end_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (s) and shaft angle (rad) of a shaft whose speed moves linearly
    from ``fr_start_hz`` to ``fr_end_hz`` over ``duration_s``."""
    t = np.arange(int(fs_hz * duration_s)) / fs_hz
    speed = fr_start_hz + (fr_end_hz - fr_start_hz) * t / duration_s
    return t, 2 * np.pi * np.cumsum(speed) / fs_hz
