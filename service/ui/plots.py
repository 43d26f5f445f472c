"""What the record page draws: its waveform and spectra reduced to the screen's width, and
the fault-frequency cursors.

A 60 s record at 48 kHz has 2.9 million samples and a 1.4 million-bin spectrum; a chart
is about a thousand pixels wide. Each pixel column gets the minimum and the maximum of
the samples (or bins) that fall in it, so every peak and every line is still drawn where
it is, in a few thousand numbers (the min/max, or "M4"-like, reduction: Jugel et al.,
"M4: a visualization-oriented time series data aggregation", PVLDB 7 (2014) 797-808).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from model.errors import ParameterError
from model.signal.display import DisplaySpectra, display_spectra
from service.errors import Unprocessable

Kind = Literal["waveform", "spectrum", "envelope"]
KINDS: tuple[Kind, ...] = ("waveform", "spectrum", "envelope")
MIN_COLUMNS, MAX_COLUMNS = 16, 4096


@dataclass(frozen=True)
class Trace:
    """One chart's data: per column its position and the min and max of what falls in it."""

    kind: Kind
    x: np.ndarray
    y_min: np.ndarray
    y_max: np.ndarray
    lo: float
    hi: float
    extent: tuple[float, float]
    step: float
    decimated: bool

    def as_json(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "x": _rounded(self.x),
            "y_min": _rounded(self.y_min),
            "y_max": _rounded(self.y_max),
            "lo": self.lo,
            "hi": self.hi,
            "extent": list(self.extent),
            "step": self.step,
            "decimated": self.decimated,
        }


def _rounded(values: np.ndarray) -> list[float]:
    """About 6 significant digits of the largest value: more than a pixel can show, and
    numbers that print short in the JSON."""
    top = float(np.max(np.abs(values))) if values.size else 0.0
    if not top > 0.0:
        return values.astype(np.float64).tolist()
    decimals = max(0, 6 - math.floor(math.log10(top)))
    return np.round(values.astype(np.float64), decimals).tolist()


def min_max_columns(
    y: np.ndarray, *, x0: float, step: float, columns: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Reduce ``y`` (sampled at ``x0 + i * step``) to at most ``columns`` columns.

    Returns the x of each column's first value, the column minima and maxima, and whether
    anything was reduced (with fewer than two values per column, ``y`` is returned as is).
    """
    n = y.size
    if n <= 2 * columns:
        x = x0 + step * np.arange(n)
        return x, y, y, False
    per = math.ceil(n / columns)
    full = (n // per) * per
    blocks = y[:full].reshape(-1, per)
    y_min, y_max = blocks.min(axis=1), blocks.max(axis=1)
    if full < n:
        y_min = np.append(y_min, y[full:].min())
        y_max = np.append(y_max, y[full:].max())
    x = x0 + step * per * np.arange(y_min.size)
    return x, y_min, y_max, True


def _window(extent: tuple[float, float], lo: float | None, hi: float | None) -> tuple[float, float]:
    first, last = extent
    lo = first if lo is None else max(first, lo)
    hi = last if hi is None else min(last, hi)
    if not lo < hi:
        raise Unprocessable(f"the range [{lo:g}, {hi:g}] is empty within [{first:g}, {last:g}]")
    return lo, hi


def trace(
    kind: Kind, y: np.ndarray, *, step: float, lo: float | None, hi: float | None, columns: int
) -> Trace:
    """The part ``[lo, hi]`` of the series ``y`` (x = i * step), reduced to ``columns``."""
    extent = (0.0, step * (y.size - 1))
    lo, hi = _window(extent, lo, hi)
    i0, i1 = math.floor(lo / step), min(y.size, math.ceil(hi / step) + 1)
    x, y_min, y_max, reduced = min_max_columns(
        np.asarray(y[i0:i1], dtype=np.float64), x0=i0 * step, step=step, columns=columns
    )
    return Trace(kind, x, y_min, y_max, lo, hi, extent, step, reduced)


class SpectraCache:
    """The spectra of the last few records opened, so that zooming costs no FFT (a few
    MB each: float32, about 5 s segments)."""

    def __init__(self, size: int = 4) -> None:
        self._size = size
        self._items: OrderedDict[tuple[object, ...], DisplaySpectra] = OrderedDict()
        self._lock = threading.Lock()

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def get(
        self,
        key: tuple[object, ...],
        samples: np.ndarray,
        fs_hz: float,
        band_hz: tuple[float, float] | None,
    ) -> DisplaySpectra:
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
        try:
            spectra = display_spectra(samples, fs_hz=fs_hz, band_hz=band_hz)
        except ParameterError as exc:
            raise Unprocessable(str(exc)) from exc
        with self._lock:
            self._items[key] = spectra
            while len(self._items) > self._size:
                self._items.popitem(last=False)
        return spectra


def load_samples(path: Path) -> np.ndarray:
    """The stored samples, memory-mapped: a zoom reads only the pages it shows."""
    return np.load(path, mmap_mode="r", allow_pickle=False)


@dataclass(frozen=True)
class Cursor:
    """A frequency to mark: a fault frequency's harmonic, or a sideband beside one."""

    family: str
    label: str
    harmonic: int
    sideband: int
    frequency_hz: float
    order: float

    def as_json(self) -> dict[str, object]:
        return {
            "family": self.family,
            "label": self.label,
            "harmonic": self.harmonic,
            "sideband": self.sideband,
            "frequency_hz": self.frequency_hz,
            "order": self.order,
        }


# family, key of its fundamental, and the modulation of its sidebands (None: none):
# an inner-race defect turns with the shaft (f_r), a ball with the cage (FTF)
# (Randall & Antoni, MSSP 25 (2011) 485-520, section 2).
CURSOR_FAMILIES: tuple[tuple[str, str, str | None], ...] = (
    ("shaft", "shaft_hz", None),
    ("ftf", "ftf_hz", None),
    ("bpfo", "bpfo_hz", None),
    ("bpfi", "bpfi_hz", "shaft_hz"),
    ("bsf", "bsf_hz", "ftf_hz"),
)
_NAMES = {"shaft": "f_r", "ftf": "FTF", "bpfo": "BPFO", "bpfi": "BPFI", "bsf": "BSF"}


def fault_cursors(
    fault_frequencies_hz: Mapping[str, float | None],
    *,
    shaft_speed_hz: float,
    harmonics: int = 5,
    sidebands: int = 1,
) -> list[Cursor]:
    """Harmonics 1..``harmonics`` of f_r, FTF, BPFO, BPFI and BSF, with sidebands
    ``k f +/- m f_r`` (BPFI) and ``k f +/- m FTF`` (BSF), ``m = 1..sidebands``; each in
    Hz and in orders of the shaft speed."""
    base = {"shaft_hz": shaft_speed_hz, **fault_frequencies_hz}
    out: list[Cursor] = []
    for family, key, modulation in CURSOR_FAMILIES:
        f0 = base.get(key)
        if f0 is None or not math.isfinite(f0) or f0 <= 0:
            continue
        name = _NAMES[family]
        mod_hz = base.get(modulation) if modulation else None
        for k in range(1, harmonics + 1):
            centre = k * f0
            out.append(_cursor(family, f"{k}×{name}", k, 0, centre, shaft_speed_hz))
            if not mod_hz:
                continue
            for m in range(1, sidebands + 1):
                mod_name = _NAMES["shaft" if modulation == "shaft_hz" else "ftf"]
                step = f"{m}" if m > 1 else ""
                for sign, text in ((-1, "−"), (1, "+")):
                    f = centre + sign * m * mod_hz
                    if f > 0:
                        label = f"{k}×{name} {text} {step}{mod_name}"
                        out.append(_cursor(family, label, k, sign * m, f, shaft_speed_hz))
    return out


def _cursor(family: str, label: str, k: int, m: int, f_hz: float, f_r: float) -> Cursor:
    return Cursor(family, label, k, m, float(f_hz), float(f_hz / f_r))
