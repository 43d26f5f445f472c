"""bearing-cm against openConMo on the same CWRU records, in the same run: ratios.

Run ``python benchmarks/bench_speed.py [DATASET_DIR]`` (default ``../shared/data/cwru``;
it needs the ``bench`` extra: ``pip install -e '.[bench]'``). It prints ratios against
peers measured in the same process tree and minute, each with its target; the absolute
seconds are printed for reference only (a loaded or slower machine changes them, the
ratios much less). Always exits 0.

* whole evaluation: ``evaluate_dataset(DIR)`` with model matching (its default: one
  process per core, a fresh signature library shared by them; then again with the
  libraries the first run stored, as ``--signatures DIR`` keeps them) against openConMo 0.0.6's
  simplest pipeline, one record after the other: ``benchmark_methods.envelope`` of the
  raw signal (the squared envelope spectrum) and a harmonic comb rule (the family whose
  first five harmonics stand highest over the spectrum's median wins, healthy below
  a threshold); target <= 0.5;
* warm diagnosis of one record (signature library in memory) at 12 and 48 kHz against
  openConMo's fast kurtogram (Antoni's, 7 levels) of the same record; target <= 0.1;
* cold first record of a bearing (nothing in memory, an empty store) against a warm
  record, in a fresh process: the very first (numba's compiled kernel loaded from its
  cache) and a second bearing's, each the median of ``N_COLD`` fresh processes;
  target <= 5.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

N_WARM = 5
COMB_HARMONICS = 5
# A family is called when its comb's mean stands this many times over the SES median.
COMB_THRESHOLD = 4.0


def _records(directory: Path) -> list[tuple[object, np.ndarray, float, float]]:
    from service.evaluation.dataset import read_dataset
    from service.evaluation.runner import decode_record

    out = []
    for spec in read_dataset(directory).records:
        samples, settled = decode_record(Path(spec.path).read_bytes(), spec)
        out.append((spec, np.asarray(samples, dtype=float), settled.fs_hz, settled.rpm))
    return out


def _openconmo_comb(spec: object, x: np.ndarray, fs_hz: float, rpm: float) -> str:
    """openConMo's envelope of the raw signal and a harmonic comb rule."""
    from openconmo.benchmark_methods import envelope

    from model.bearing import fault_frequencies

    f, spectrum = envelope(x - x.mean(), fs_hz)
    spectrum = np.abs(spectrum)
    ff = fault_frequencies(spec.geometry, shaft_speed_hz=rpm / 60.0)  # type: ignore[attr-defined]
    floor = float(np.median(spectrum[1:])) or 1e-30
    df = f[1] - f[0]
    scores = {}
    for family, f0 in (("outer", ff.bpfo_hz), ("inner", ff.bpfi_hz), ("ball", ff.two_bsf_hz)):
        lines = []
        for k in range(1, COMB_HARMONICS + 1):
            # +/- 2 % slip around each harmonic
            lo, hi = int(k * f0 * 0.98 / df), int(k * f0 * 1.02 / df) + 1
            lines.append(float(spectrum[lo:hi].max()) if hi <= spectrum.size else 0.0)
        scores[family] = float(np.mean(lines)) / floor
    best = max(scores, key=scores.__getitem__)
    return best if scores[best] >= COMB_THRESHOLD else "healthy"


def _whole_evaluation(directory: Path, records: list) -> tuple[float, float, float, float, float]:
    import tempfile

    from service.evaluation import evaluate_dataset

    with tempfile.TemporaryDirectory() as kept:
        t0 = time.perf_counter()
        ours = evaluate_dataset(directory, model_matching=True, signature_dir=kept)
        t_ours = time.perf_counter() - t0
        # a second run finds the libraries the first one stored (--signatures DIR)
        t0 = time.perf_counter()
        evaluate_dataset(directory, model_matching=True, signature_dir=kept)
        t_stored = time.perf_counter() - t0
    t0 = time.perf_counter()
    # the peer reads and decodes each record too
    peer = [_openconmo_comb(*r) for r in _records(directory)]
    t_peer = time.perf_counter() - t0
    race = [i for i, r in enumerate(records) if r[0].label in ("healthy", "outer", "inner")]
    peer_acc = sum(peer[i] == records[i][0].label for i in race) / max(len(race), 1)
    return t_ours, t_stored, t_peer, float(ours.accuracy_race_healthy or 0.0), peer_acc


def _median_s(fn: object, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _warm(records: list) -> list[tuple[float, float, float]]:
    from openconmo.kurtogram import fast_kurtogram

    from model.diagnosis import diagnose

    out = []
    for fs_wanted in (12_000.0, 48_000.0):
        spec, x, fs_hz, rpm = next(
            r for r in records if r[2] == fs_wanted and r[0].label != "healthy"
        )

        def ours(spec=spec, x=x, fs_hz=fs_hz, rpm=rpm) -> object:
            return diagnose(
                x,
                fs_hz=fs_hz,
                geometry=spec.geometry,
                shaft_speed_hz=rpm / 60.0,
                load_n=spec.load_n,
            )

        ours()  # the library, once
        t_ours = _median_s(ours, N_WARM)
        # it centres its input in place: a copy each time
        t_peer = _median_s(
            lambda x=x, fs_hz=fs_hz: fast_kurtogram(x.copy(), fs_hz, nlevel=7), N_WARM
        )
        out.append((fs_wanted, t_ours, t_peer))
    return out


_COLD = r"""
import json, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from service.evaluation.dataset import read_dataset
from service.evaluation.runner import decode_record
from service.settle import diagnose_settled

specs = read_dataset(sys.argv[2]).records
first = {}
for spec in specs:
    if spec.label != "healthy" and spec.fs_hz in (None, 12000.0):
        first.setdefault(spec.geometry.name, spec)
times = []
for spec in list(first.values())[:2] + [list(first.values())[0]] * 3:
    x, settled = decode_record(Path(spec.path).read_bytes(), spec)
    t0 = time.perf_counter()
    diagnose_settled(x, settled, model_matching=True)
    times.append(time.perf_counter() - t0)
print(json.dumps(times))
"""


# Fresh processes timed for the cold figures (one takes about a second).
N_COLD = 5


def _cold(directory: Path) -> tuple[float, float, float]:
    out = subprocess.run(
        [sys.executable, "-c", _COLD, str(REPO), str(directory)],
        capture_output=True,
        text=True,
        check=True,
        timeout=1800,
    )
    times = json.loads(out.stdout.strip().splitlines()[-1])
    return times[0], times[1], statistics.median(times[2:])


def _line(name: str, ratio: float, target: float, ours: float, peer: float, peer_name: str) -> None:
    status = "meets" if ratio <= target else "misses"
    print(
        f"{name}: ratio {ratio:.3f} ({status} target <= {target:g}); "
        f"for reference: bearing-cm {ours:.3f} s, {peer_name} {peer:.3f} s"
    )


def main() -> int:
    directory = Path(sys.argv[1] if len(sys.argv) > 1 else REPO.parent / "shared/data/cwru")
    if not (directory / "manifest.csv").exists():
        print(f"bench_speed: no dataset at {directory}; skipped")
        return 0
    try:
        import openconmo  # noqa: F401
    except ImportError:
        print("bench_speed: openconmo is not installed (pip install -e '.[bench]'); skipped")
        return 0
    print(f"cpus={os.cpu_count()} load_avg_1min={os.getloadavg()[0]:.1f}")
    records = _records(directory)
    t_ours, t_stored, t_peer, acc_ours, acc_peer = _whole_evaluation(directory, records)
    for name, t in (("libraries simulated", t_ours), ("libraries stored", t_stored)):
        _line(
            f"whole evaluation of {len(records)} records (model matching, {name})",
            t / t_peer,
            0.5,
            t,
            t_peer,
            "openConMo envelope + comb",
        )
    print(f"  healthy/outer/inner accuracy: bearing-cm {acc_ours:.3f}, peer {acc_peer:.3f}")
    for fs_hz, ours, peer in _warm(records):
        _line(
            f"warm diagnosis, one {fs_hz / 1000:.0f} kHz record",
            ours / peer,
            0.1,
            ours,
            peer,
            "openConMo fast kurtogram",
        )
    # one fresh process is one sample of the cold path: the median of N_COLD of them
    colds = [_cold(directory) for _ in range(N_COLD)]
    very_first, first_of_second, warm = (statistics.median(c[i] for c in colds) for i in range(3))
    _line(
        "cold first record of a bearing", first_of_second / warm, 5.0, first_of_second, warm, "warm"
    )
    _line("cold very first record (kernel load)", very_first / warm, 5.0, very_first, warm, "warm")
    print(f"load_avg_1min={os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    main()
    sys.exit(0)
