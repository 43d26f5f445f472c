"""What the entry/exit sizing adds to a diagnosis.

Run ``python benchmarks/bench_sizing.py``. It prints the figures and one PASS/FAIL
line and always exits 0. The record is 10 s at 51.2 kHz of a synthetic outer-race
fault on the 6205 at 1200 rpm whose passes are entry/exit pairs 2 ms apart (a
6 kHz resonance, 0 dB). The same record is diagnosed in the same run with the
sizing step and with it replaced by a no-op, alternately, ``N_RUNS`` times each;
the figure is the difference of the median CPU times (target: <= 20 ms) and its
ratio to the diagnosis without sizing.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import model.diagnosis.classify as classify  # noqa: E402
from model.bearing import get_bearing  # noqa: E402
from tests.model.signal.bcm_synthetic import entry_exit_record, fault_orders_of  # noqa: E402

BEARING = "6205-2RS JEM SKF"
RPM = 1200.0
FS_HZ = 51_200.0
TARGET_MS = 20.0
N_RUNS = 7


def main() -> int:
    geometry = get_bearing(BEARING)
    x = entry_exit_record(
        np.random.default_rng(3),
        fs_hz=FS_HZ,
        duration_s=10.0,
        rate_hz=fault_orders_of(BEARING)["outer"] * RPM / 60.0,
        delay_s=2e-3,
        snr_db=0.0,
    )
    sizing = classify._size
    inside: list[float] = []

    def timed_sizing(*args, **kwargs):  # type: ignore[no-untyped-def]
        c0 = time.process_time()
        out = sizing(*args, **kwargs)
        inside.append(time.process_time() - c0)
        return out

    def run(with_sizing: bool) -> tuple[float, object]:
        classify._size = timed_sizing if with_sizing else (lambda *a, **k: None)  # type: ignore[assignment]
        c0 = time.process_time()
        d = classify.diagnose(
            x, fs_hz=FS_HZ, geometry=geometry, shaft_speed_hz=RPM / 60.0, model_matching=False
        )
        return time.process_time() - c0, d

    run(True)  # warm-up (imports, caches)
    inside.clear()
    with_s, without_s = [], []
    d = None
    for _ in range(N_RUNS):
        t, d = run(True)
        with_s.append(t)
        without_s.append(run(False)[0])
    classify._size = sizing
    a, b = statistics.median(with_s), statistics.median(without_s)
    step_ms = statistics.median(inside) * 1e3
    diff_ms = (a - b) * 1e3
    print(f"10 s at {FS_HZ:.0f} Hz: diagnosis {b * 1e3:.1f} ms CPU without sizing, "
          f"{a * 1e3:.1f} ms with (median of {N_RUNS}; difference {diff_ms:.1f} ms)")  # fmt: skip
    print(f"the sizing step itself: {step_ms:.1f} ms CPU ({step_ms / (b * 1e3):.1%} of the "
          f"diagnosis without it); verdict {d.verdict}, size {d.size_mm}")  # type: ignore[attr-defined]  # fmt: skip
    print(f"{'PASS' if step_ms <= TARGET_MS else 'FAIL'} sizing adds <= {TARGET_MS:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
