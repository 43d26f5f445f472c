"""Record quality: what a record must pass before its diagnosis can be trusted.

A dead, saturated or broken sensor does not give a healthy-looking record by
chance: an all-zero record has no fault lines, so a detector that only looks
for fault lines calls it healthy. These checks run on the samples the
diagnosis reads (one block at a time, :class:`QualityMonitor`) and on what the
diagnosis learns on the way (the sampling rate against the band it needs, the
speed confirmation). A failed check makes the verdict ``no_call``; a warning is
reported and the diagnosis stands.

Flags
-----
``flat_line``       every sample equal (zero, or a constant: ``dc_only``).
``dc_only``         a constant offset, no vibration on it.
``extreme_values``  magnitudes at the float32 range's ends (overflowed, or
                    subnormal: a broken scaling, not a measurement).
``clipped``         a share of the samples sits on the record's extreme values
                    (the converter's rails): the impacts are cut off.
``stuck_values``    runs of identical samples (a frozen converter or a
                    dropped link repeating its last value).
``spikes``          isolated one-sample outliers (electrical interference, a
                    loose connector; a warning: at a low sampling rate a real
                    impact can be one sample, and the envelope averaging leaves
                    out the segments that hold a burst).
``low_band_energy`` almost no energy above the fault combs' reach, where the
                    structural resonances an impact rings must be.
``fs_too_low``      the sampling rate leaves no band for the envelope combs.
``speed_varying``   the shaft speed changes during the record by more than
                    twice the widest slip window the combs search: every line
                    smears, so neither a fault nor its absence can be read.
``speed_unconfirmed`` no shaft line confirms the nominal speed (a warning:
                    the combs were searched around the nominal value).
``order_tracked``   the speed changed as for ``speed_varying``, but the
                    once-per-turn line gave the shaft angle: the record was
                    resampled at equal angle steps and diagnosed at its mean
                    speed (a warning).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# A value this large is at the float32 limit (3.4e38) for any real sensor scale,
# and a magnitude this small is below float32's smallest normal (1.2e-38).
EXTREME_MAGNITUDE = 1e30
SUBNORMAL_MAGNITUDE = 1e-30
# Clipping: more than this share of samples within a part in 10^4 of the
# record's extreme values (a Gaussian record puts ~1e-5 of its samples there;
# a clean impulsive record, a few samples per impact peak).
CLIPPED_SHARE = 1e-3
_RAIL_TOLERANCE = 1e-4
# ... and more of them there than in the 5 % of the span just inside the rails.
_INSIDE_SHARE = 0.05
# Stuck: a run of this many identical consecutive samples (and at least 1 ms):
# a 16-bit converter on a live accelerometer repeats a value a few times at most.
STUCK_RUN_SAMPLES = 32
STUCK_RUN_S = 1e-3
# A spike: a sample more than this many robust standard deviations from the
# median whose neighbours both are ordinary samples (within _NEIGHBOUR_SIGMAS).
# A structural resonance rings for several samples, so an impact is never one.
SPIKE_SIGMAS = 30.0
_NEIGHBOUR_SIGMAS = 6.0
# More spikes than this share of the samples raise the warning.
SPIKE_SHARE = 1e-4
# Energy above the combs' reach below this share of the record's variance.
LOW_BAND_ENERGY_SHARE = 1e-6

FAILING = frozenset(
    {
        "flat_line",
        "dc_only",
        "extreme_values",
        "clipped",
        "stuck_values",
        "low_band_energy",
        "fs_too_low",
        "speed_varying",
    }
)

_SENTENCES = {
    "flat_line": "every sample is the same value (a dead or disconnected sensor)",
    "dc_only": "the record is a constant offset with no vibration on it",
    "extreme_values": "sample magnitudes sit at the float32 range's ends (a broken scaling)",
    "clipped": "many samples sit on the record's extreme values (the sensor or converter "
    "saturated)",
    "stuck_values": "the record holds long runs of one repeated value (a frozen converter "
    "or a dropped link)",
    "spikes": "isolated one-sample spikes (electrical interference or a loose connector)",
    "low_band_energy": "almost no energy above the fault frequencies, where the impacts ring",
    "fs_too_low": "the sampling rate leaves no band for envelope analysis",
    "speed_varying": "the shaft speed changes during the record (its envelope lines smear); "
    "take records at a steady speed",
    "speed_unconfirmed": "no shaft line confirms the nominal speed",
    "order_tracked": "the shaft speed changed during the record: it was resampled at equal "
    "shaft-angle steps and diagnosed at its mean speed",
}


@dataclass(frozen=True)
class RecordQuality:
    """Outcome of the quality checks: ``ok`` unless a failing flag is raised."""

    flags: tuple[str, ...] = ()
    details: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not any(f in FAILING for f in self.flags)

    @property
    def message(self) -> str:
        if not self.flags:
            return "record passed every quality check"
        failing = [_SENTENCES[f] for f in self.flags if f in FAILING]
        warning = [_SENTENCES[f] for f in self.flags if f not in FAILING]
        parts = []
        if failing:
            parts.append("not diagnosed: " + "; ".join(failing))
        if warning:
            parts.append("warning: " + "; ".join(warning))
        return ". ".join(parts).capitalize() + "."

    def with_flag(self, flag: str, **details: float) -> RecordQuality:
        if flag not in _SENTENCES:
            raise ValueError(f"unknown quality flag {flag!r}")
        flags = self.flags if flag in self.flags else (*self.flags, flag)
        return RecordQuality(flags=flags, details={**self.details, **details})

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "flags": list(self.flags),
            "message": self.message,
            "details": {k: float(v) for k, v in self.details.items()},
        }


class QualityMonitor:
    """Accumulates the sample checks over a record's blocks (call it on each block).

    Parameters
    ----------
    fs_hz : float
        Sampling rate, Hz (sets the 1 ms floor of a stuck run).
    """

    def __init__(self, *, fs_hz: float) -> None:
        self._stuck_run = max(STUCK_RUN_SAMPLES, int(np.ceil(STUCK_RUN_S * fs_hz)))
        self.n = 0
        self._sum = 0.0
        self._sumsq = 0.0
        self._max = -np.inf
        self._min = np.inf
        self._abs_max = 0.0
        self._abs_min_nonzero = np.inf
        self._longest_run = 0
        self._spikes = 0
        self._rails: list[np.ndarray] = []  # each block's samples nearest its extremes

    def __call__(self, block: np.ndarray) -> None:
        """Add one block's checks to the record's.

        The deviations, magnitudes and the partition for the rails are computed in
        one scratch array of the block's length, each in turn, so that a long block
        costs one extra copy of itself, not one per check (the same numbers).
        """
        x = np.asarray(block, dtype=np.float64)
        if x.size == 0:
            return
        self.n += x.size
        mean = float(np.mean(x))
        self._sum += mean * x.size
        scratch = np.subtract(x, mean)
        self._sumsq += float(np.sum(np.square(scratch, out=scratch))) + mean * mean * x.size
        self._max = max(self._max, float(x.max()))
        self._min = min(self._min, float(x.min()))
        ax = np.abs(x, out=scratch)
        self._abs_max = max(self._abs_max, float(ax.max()))
        # the smallest nonzero magnitude (inf when every sample is zero)
        nonzero = np.greater(ax, 0.0)
        smallest = float(np.min(ax, where=nonzero, initial=np.inf))
        self._abs_min_nonzero = min(self._abs_min_nonzero, smallest)
        del ax, nonzero
        self._longest_run = max(self._longest_run, _longest_run(x))
        self._spikes += _count_spikes(x, scratch=scratch)
        # keep the top and bottom of each block: enough to count rail hits later
        k = min(x.size, max(int(CLIPPED_SHARE * x.size) * 4 + 8, 64))
        part = scratch
        part[...] = x
        part.partition((k - 1, x.size - k))
        self._rails.append(np.concatenate([part[:k], part[x.size - k :]]))

    def result(self) -> RecordQuality:
        """The flags raised by the samples seen so far."""
        q = RecordQuality()
        if self.n == 0:
            return q
        mean = self._sum / self.n
        var = max(self._sumsq / self.n - mean * mean, 0.0)
        std = float(np.sqrt(var))
        if self._abs_max >= EXTREME_MAGNITUDE or (
            self._abs_max > 0 and self._abs_max < SUBNORMAL_MAGNITUDE
        ):
            return q.with_flag("extreme_values", max_abs=self._abs_max)
        if self._max == self._min:
            return q.with_flag("flat_line" if mean == 0 else "dc_only", value=mean)
        if std <= 1e-9 * abs(mean):
            return q.with_flag("dc_only", std=std, mean=mean)
        span = self._max - self._min
        tol = _RAIL_TOLERANCE * span
        rails = np.concatenate(self._rails)
        at_rail = int(np.sum(rails >= self._max - tol) + np.sum(rails <= self._min + tol))
        inside = _INSIDE_SHARE * span
        near = int(
            np.sum((rails >= self._max - inside) & (rails < self._max - tol))
            + np.sum((rails <= self._min + inside) & (rails > self._min + tol))
        )
        share = at_rail / self.n
        # a pile-up on the rails (more there than just inside them), not a coarse
        # quantisation whose top level is merely populated
        if share > CLIPPED_SHARE and at_rail >= 10 and at_rail > near:
            q = q.with_flag("clipped", clipped_share=share)
        if self._longest_run >= self._stuck_run:
            q = q.with_flag("stuck_values", longest_run=float(self._longest_run))
        if self._spikes:
            share = self._spikes / self.n
            if share > SPIKE_SHARE:
                q = q.with_flag("spikes", spike_share=share)
        return q


# Samples compared per pass in ``_longest_run``: bounds its index arrays.
_RUN_CHUNK = 2**16


def _longest_run(x: np.ndarray) -> int:
    """Length of the longest run of identical consecutive samples.

    The changes are found a chunk at a time (``x[i + 1] != x[i]``, which for finite
    samples is ``diff != 0``), so the index arrays stay small for a long block.
    """
    n = x.size
    if n < 2:
        return int(n)
    longest = 0
    last = -1  # index of the last sample before a change (-1: the start)
    for lo in range(0, n - 1, _RUN_CHUNK):
        hi = min(lo + _RUN_CHUNK, n - 1)
        change = np.flatnonzero(x[lo + 1 : hi + 1] != x[lo:hi])
        if change.size:
            change += lo
            longest = max(longest, int(change[0]) - last)
            if change.size > 1:
                longest = max(longest, int(np.max(np.diff(change))))
            last = int(change[-1])
    return max(longest, n - 1 - last)


def _count_spikes(x: np.ndarray, *, scratch: np.ndarray | None = None) -> int:
    """Isolated one-sample outliers beyond ``SPIKE_SIGMAS`` robust deviations.

    ``scratch``, an array of ``x``'s shape, takes the deviations (none is allocated).
    """
    if x.size < 5:
        return 0
    # the robust level and scale from a regular subsample of about 16k samples:
    # the same estimate within a few per cent, at a fraction of the cost
    sub = x[:: max(x.size // 16384, 1)] if x.size > 16384 else x
    med = float(np.median(sub))
    sigma = 1.4826 * float(np.median(np.abs(sub - med)))
    if sigma <= 0:
        return 0
    d = np.subtract(x, med, out=scratch)
    np.abs(d, out=d)
    cand = np.flatnonzero(d[1:-1] > SPIKE_SIGMAS * sigma) + 1
    if cand.size == 0:
        return 0
    lone = (d[cand - 1] < _NEIGHBOUR_SIGMAS * sigma) & (d[cand + 1] < _NEIGHBOUR_SIGMAS * sigma)
    return int(np.sum(lone))


def band_energy_share(power: np.ndarray, frequency_hz: np.ndarray, above_hz: float) -> float:
    """Share of a power spectrum's total (DC left out) above ``above_hz``."""
    p = np.asarray(power, dtype=float)[1:]
    f = np.asarray(frequency_hz, dtype=float)[1:]
    total = float(p.sum())
    if total <= 0:
        return 0.0
    return float(p[f > above_hz].sum() / total)
