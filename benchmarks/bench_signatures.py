"""Build time of the simulated signature library (cold and warm cache).

Run ``python benchmarks/bench_signatures.py``. It prints the figures and one
PASS/FAIL line per target and always exits 0:

* a cold library for one bearing, speed and unknown load (3 loads x 3 hypotheses x
  11 sizes + 3 healthy runs = 102 simulations in one batched call) builds in a few
  seconds at most (target: <= 5 s on 2 cores), with the compiled kernel already
  on disk (numba cache), as in a running service;
* a cold library at a known load (34 simulations): proportionally faster;
* a warm (in-memory) hit costs well under a millisecond;
* a persistent-store hit (JSON round trip, as from SQL) costs a few milliseconds.

The numba compile of a fresh environment happens once per installation and is
reported separately by ``benchmarks/bench_simulator.py``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from model.bearing import get_bearing  # noqa: E402
from model.diagnosis.signatures import (  # noqa: E402
    build_signature_library,
    clear_signature_cache,
)

COLD_TARGET_S = 5.0
WARM_TARGET_S = 1e-3


class _JsonStore:
    def __init__(self) -> None:
        self.rows: dict[str, str] = {}

    def get(self, key: str) -> bytes | None:
        text = self.rows.get(key)
        return None if text is None else text.encode()

    def put(self, key: str, value: dict) -> None:  # type: ignore[type-arg]
        self.rows[key] = json.dumps(value)


def _timed(fn, repeat: int = 1) -> float:  # type: ignore[no-untyped-def]
    return _timed_cpu(fn, repeat)[0]


def _timed_cpu(fn, repeat: int = 1) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Best wall time and best process CPU time (all threads) of ``repeat`` runs, s."""
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu


def main() -> int:
    geometry = get_bearing("6205-2RS JEM SKF")
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f}")

    # Warm the compiled kernel (loaded from numba's on-disk cache) with a tiny build.
    build_signature_library(geometry, shaft_speed_hz=10.0, load_n=100.0, sizes_mm=(0.2, 0.4))
    clear_signature_cache()

    def cold_unknown() -> None:
        clear_signature_cache()
        build_signature_library(geometry, shaft_speed_hz=29.95)

    def cold_known() -> None:
        clear_signature_cache()
        build_signature_library(geometry, shaft_speed_hz=29.95, load_n=1000.0)

    t_cold, cpu_cold = _timed_cpu(cold_unknown, repeat=2)
    t_known, cpu_known = _timed_cpu(cold_known, repeat=2)
    build_signature_library(geometry, shaft_speed_hz=29.95)
    t_warm = _timed(lambda: build_signature_library(geometry, shaft_speed_hz=29.95), repeat=50)

    store = _JsonStore()
    clear_signature_cache()
    build_signature_library(geometry, shaft_speed_hz=29.95, store=store)

    def store_hit() -> None:
        clear_signature_cache()
        build_signature_library(geometry, shaft_speed_hz=29.95, store=store)

    t_store = _timed(store_hit, repeat=5)
    size_kb = len(next(iter(store.rows.values()))) / 1024

    print(
        f"cold library, load unknown (102 simulations): {t_cold:.2f} s wall, {cpu_cold:.2f} s CPU"
    )
    print(
        f"cold library, load known (34 simulations):   {t_known:.2f} s wall, {cpu_known:.2f} s CPU"
    )
    print(f"warm in-memory hit:                          {t_warm * 1e6:.1f} us")
    print(f"persistent-store hit (JSON, {size_kb:.0f} kB):          {t_store * 1e3:.2f} ms")
    # On a machine busy with other work the wall time measures the others too; the
    # CPU time of this process (both threads) bounds the wall time on 2 idle cores.
    busy = os.getloadavg()[0] > (os.cpu_count() or 1)
    judged = cpu_cold if busy else t_cold
    basis = "CPU time (machine busy)" if busy else "wall time"
    verdict = "PASS" if judged <= COLD_TARGET_S else "FAIL"
    print(f"{verdict}: cold library <= {COLD_TARGET_S:.0f} s ({judged:.2f} s, {basis})")
    verdict = "PASS" if t_warm <= WARM_TARGET_S else "FAIL"
    print(f"{verdict}: warm hit <= 1 ms ({t_warm * 1e6:.1f} us)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
