"""A hint for a shaft speed given in the wrong unit.

When no shaft-rate comb stands out near the nominal speed, a speed typed in Hz where
rev/min was asked (``rpm=30`` for 1800 rev/min), or the reverse, shows as a comb at 60
or 1/60 times the nominal value. ``speed_unit_hint`` looks there with the same test as
:func:`model.signal.speed.refine_speed` and returns the speed it finds, or None.
"""

from __future__ import annotations

import numpy as np

from model.errors import ParameterError
from model.signal.source import BlockSource, RecordSource
from model.signal.speed import N_SHAFT_HARMONICS, refine_speed

__all__ = ["UNIT_FACTORS", "speed_unit_hint"]

# rev/min <-> rev/s: the unit mistakes looked for.
UNIT_FACTORS = (60.0, 1.0 / 60.0)
# The analysed stretch: the first 2**19 samples (10.2 s at 51.2 kHz) hold 4 periods of a
# shaft turning at 0.4 Hz, the comb's least; its spectrum is what the worker holds.
_MAX_SAMPLES = 1 << 19
_SEARCH_FRACTION = 0.1


def speed_unit_hint(
    samples: np.ndarray | BlockSource, *, fs_hz: float, nominal_hz: float
) -> float | None:
    """The shaft speed, Hz, found at 60 or 1/60 times ``nominal_hz``, or None.

    Parameters
    ----------
    samples : ndarray, shape (n,), or BlockSource
        Raw record, n >= 256.
    fs_hz : float
        Sampling rate, Hz, > 0.
    nominal_hz : float
        The nominal shaft speed that found no shaft line, Hz, > 0.
    """
    source = RecordSource("samples", samples, min_length=256)
    x = source.block(0, min(source.n_samples, _MAX_SAMPLES))
    for factor in UNIT_FACTORS:
        candidate_hz = nominal_hz * factor
        if N_SHAFT_HARMONICS * candidate_hz * (1 + _SEARCH_FRACTION) >= fs_hz / 2:
            continue
        # a comb needs a few lines' resolution: 4 bins per shaft period at least
        if x.size / fs_hz < 4.0 / candidate_hz:
            continue
        try:
            speed = refine_speed(
                x, fs_hz=fs_hz, nominal_hz=candidate_hz, search_fraction=_SEARCH_FRACTION
            )
        except ParameterError:
            continue
        if speed.refined:
            return speed.shaft_speed_hz
    return None
