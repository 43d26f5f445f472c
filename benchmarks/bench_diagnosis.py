"""Time and peak memory of a full ``diagnose`` call (signature library cached).

Run ``python benchmarks/bench_diagnosis.py``. It prints the figures, for reference
only: the targets are ratios against a peer in the same run, judged by
``benchmarks/bench_speed.py``. Always exits 0. The record is 10 s of a
synthetic inner-race fault (impulses at BPFI ringing 3 kHz, shaft lines, white
noise) on the 6205, at 12 kHz and at 48 kHz:

* warm: signature library already in memory (the service's steady state);
  median of several runs; peak Python memory by ``tracemalloc``;
* cold: the signature library is cleared first, so the call simulates it;
* evidence only (``model_matching=False``) for comparison.

The machine's load average is printed before and after: wall times are only
meaningful when nothing else runs; the process CPU time is printed too for
every figure (closer to the idle machine's wall time under load, since the
engine is single-threaded).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from model.bearing import fault_frequencies, get_bearing  # noqa: E402
from model.diagnosis import diagnose  # noqa: E402
from model.diagnosis.signatures import clear_signature_cache  # noqa: E402

SAMPLING_RATES_HZ = (12_000.0, 48_000.0)
N_RUNS = 5
BEARING = "6205-2RS JEM SKF"
RPM = 1772.0


def _record(fs_hz: float, duration_s: float = 10.0, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    fr = RPM / 60.0
    bpfi = fault_frequencies(get_bearing(BEARING), shaft_speed_hz=fr).bpfi_hz * 1.005
    n = int(fs_hz * duration_s)
    t = np.arange(n) / fs_hz
    x = np.zeros(n)
    t_imp = np.arange(0.0, duration_s, 1.0 / bpfi)
    t_imp = t_imp + rng.normal(0.0, 0.01 / bpfi, t_imp.size)
    idx = np.clip(np.rint(t_imp * fs_hz).astype(int), 0, n - 1)
    np.add.at(x, idx, 1.0 + 0.8 * np.cos(2 * np.pi * fr * t_imp))
    tt = np.arange(int(fs_hz * 0.01)) / fs_hz
    ring = np.exp(-0.05 * 2 * np.pi * 3000 * tt) * np.sin(2 * np.pi * 3000 * tt)
    y = np.convolve(x, ring)[:n]
    y += 0.3 * y.std() * np.sin(2 * np.pi * fr * t) + 0.15 * y.std() * np.sin(4 * np.pi * fr * t)
    return y + rng.standard_normal(n) * y.std() * 10 ** (12 / 20)


def _time(
    x: np.ndarray, fs_hz: float, model_matching: bool, n_runs: int
) -> tuple[float, float, object]:
    """Median wall time, median CPU time of this process, last Diagnosis."""
    geom = get_bearing(BEARING)
    wall, cpu = [], []
    d = None
    for _ in range(n_runs):
        c0, t0 = time.process_time(), time.perf_counter()
        d = diagnose(
            x, fs_hz=fs_hz, geometry=geom, shaft_speed_hz=RPM / 60.0, model_matching=model_matching
        )
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), d


def _peak_mib(x: np.ndarray, fs_hz: float) -> float:
    geom = get_bearing(BEARING)
    tracemalloc.start()
    diagnose(x, fs_hz=fs_hz, geometry=geom, shaft_speed_hz=RPM / 60.0, model_matching=True)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def main() -> int:
    print(f"cpus={os.cpu_count()} load_avg_1min={_load():.1f}")
    matching_ok = True
    for fs_hz in SAMPLING_RATES_HZ:
        x = _record(fs_hz)
        clear_signature_cache()
        try:
            t_cold, c_cold, _ = _time(x, fs_hz, model_matching=True, n_runs=1)
        except Exception as exc:  # the simulator may be unavailable
            print(f"fs={fs_hz:.0f} Hz: model matching failed ({exc!r}); evidence only")
            matching_ok = False
            t_cold = c_cold = float("nan")
        t_warm, c_warm, d = _time(x, fs_hz, model_matching=matching_ok, n_runs=N_RUNS)
        t_ev, c_ev, _ = _time(x, fs_hz, model_matching=False, n_runs=N_RUNS)
        peak = _peak_mib(x, fs_hz) if matching_ok else float("nan")
        verdict = getattr(d, "verdict", "?")
        print(
            f"fs={fs_hz:.0f} Hz, 10 s: warm {t_warm:.3f} s wall / {c_warm:.3f} s CPU "
            f"(median of {N_RUNS}), "
            f"cold signatures {t_cold:.2f} s / {c_cold:.2f} s CPU, "
            f"evidence only {t_ev:.3f} s / {c_ev:.3f} s CPU, "
            f"peak memory {peak:.1f} MiB, verdict {verdict}"
        )
    print(f"load_avg_1min={_load():.1f} at the end")
    return 0


if __name__ == "__main__":
    main()
    sys.exit(0)
