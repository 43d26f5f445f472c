"""Benchmark of the Hertzian bearing simulator against a plain solve_ivp implementation.

Run ``python benchmarks/bench_simulator.py``. It prints the figures and one PASS/FAIL
line per target of issue 3 and always exits 0:

* BPFO-harmonic amplitudes of the compiled RK4 and of ``scipy.integrate.solve_ivp``
  (RK45, max_step = output interval, rtol = 1e-6) agree within 2 %;
* >= 100x faster per simulated second for one parameter set;
* >= 300x faster per simulation when 32 defect sizes run in one batched call.

The reference integrates the same equations (``model.bearing.equations_of_motion``)
over a short record (it needs ~15 s of CPU per simulated second) and is compared per simulated
second. Also reported: the time of the first call (the numba compile, ~9 s of CPU on a
2-core machine, when the on-disk cache is cold; ``--compile`` measures it in a fresh
process with an empty cache) and the signature-library workload, 16 sizes x 2 races x 1 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import integrate

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from model.bearing import (  # noqa: E402
    Defect,
    SimulationCase,
    dynamics_parameters,
    equations_of_motion,
    fault_frequencies,
    get_bearing,
    line_amplitude,
    simulate_batch,
    simulate_response,
)
from model.signal import amplitude_spectrum  # noqa: E402

FS_HZ = 20_000.0
REFERENCE_DURATION_S = 0.3
N_HARMONICS = 8
BATCH_SIZES = 32


def _target(ok: bool, text: str) -> None:
    print(f"[{'PASS' if ok else 'FAIL'}] {text}")


def _best_of(n: int, fn):  # type: ignore[no-untyped-def]
    """Best wall-clock and CPU time of n runs (the best resists other load on the host)."""
    wall, cpu = float("inf"), float("inf")
    for _ in range(n):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def _compile_time_s() -> float:
    code = (
        "import time; t = time.perf_counter();"
        "from model.bearing import get_bearing, simulate_response, SimulationCase;"
        "simulate_response(get_bearing('6305 (Patil 2010)'), SimulationCase(20.0, 100.0),"
        " duration_s=0.01, transient_s=0.0); print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(REPO)}
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    return float(out.stdout.strip().splitlines()[-1])


def _harmonics(samples: np.ndarray, bpfo_hz: float) -> np.ndarray:
    spec = amplitude_spectrum(samples, fs_hz=FS_HZ)
    freq, amp = spec.frequency_hz, spec.amplitude
    return np.array(
        [
            line_amplitude(freq, amp, k * bpfo_hz, half_width_hz=2.0)
            for k in range(1, N_HARMONICS + 1)
        ]
    )


def main() -> int:
    bearing = get_bearing("6305 (Patil 2010)")
    bpfo = fault_frequencies(bearing, shaft_speed_hz=20.0).bpfo_hz
    case = SimulationCase(20.0, 100.0, Defect("outer", 0.5e-3, 0.1e-3))
    print("bearing-cm simulator benchmark: 6305 (Patil 2010), 1200 rpm, 100 N, outer 0.5 mm")
    print(
        f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, "
        f"python {sys.version.split()[0]}"
    )

    warm_s, _ = _best_of(1, lambda: simulate_response(bearing, case, duration_s=0.01))
    print(f"first call (numba compile on a cold cache, else cache load): {warm_s:.2f} s")
    if "--compile" in sys.argv[1:]:
        print(f"numba compile, empty cache, fresh process: {_compile_time_s():.1f} s")

    # Same start (static equilibrium), same record, no transient dropped, on both sides.
    fast = simulate_response(
        bearing, case, duration_s=REFERENCE_DURATION_S, fs_hz=FS_HZ, transient_s=0.0
    )
    params = dynamics_parameters(bearing, case)
    state0 = [fast.displacement_x[0], 0.0, fast.displacement_y[0], 0.0]
    w0, c0 = time.perf_counter(), time.process_time()
    reference = integrate.solve_ivp(
        equations_of_motion,
        (0.0, fast.time_s[-1]),
        state0,
        method="RK45",
        t_eval=fast.time_s,
        args=(params,),
        rtol=1e-6,
        # Displacements are micrometres: absolute tolerances in proportion.
        atol=[1e-12, 1e-9, 1e-12, 1e-9],
        max_step=1.0 / FS_HZ,
    )
    ivp_wall = (time.perf_counter() - w0) / REFERENCE_DURATION_S
    ivp_cpu = (time.process_time() - c0) / REFERENCE_DURATION_S
    ref_acc = np.array(
        [
            equations_of_motion(t, y, params)[1]
            for t, y in zip(reference.t, reference.y.T, strict=True)
        ]
    )
    lines_fast = _harmonics(fast.acceleration_x, bpfo)
    lines_ref = _harmonics(ref_acc, bpfo)
    worst = float(np.max(np.abs(lines_fast / lines_ref - 1.0)))
    print(
        f"solve_ivp RK45 over {REFERENCE_DURATION_S} s ({reference.nfev} evaluations): "
        f"{ivp_wall:.1f} s wall, {ivp_cpu:.1f} s CPU per simulated second"
    )
    print("BPFO harmonics 1..8, m/s^2, RK4:       " + " ".join(f"{v:.4g}" for v in lines_fast))
    print("BPFO harmonics 1..8, m/s^2, solve_ivp: " + " ".join(f"{v:.4g}" for v in lines_ref))
    _target(worst < 0.02, f"BPFO-harmonic amplitudes agree: worst {100 * worst:.3f} % (< 2 %)")

    single_wall, single_cpu = _best_of(
        3, lambda: simulate_response(bearing, case, duration_s=1.0, fs_hz=FS_HZ, transient_s=0.0)
    )
    print(
        f"RK4, one parameter set: {1000 * single_wall:.1f} ms wall, "
        f"{1000 * single_cpu:.1f} ms CPU per simulated second "
        f"(CPU ratio {ivp_cpu / single_cpu:.0f}x)"
    )
    ratio = ivp_wall / single_wall
    _target(ratio >= 100, f"one set: {ratio:.0f}x faster per simulated second (>= 100x)")

    sizes = np.linspace(0.1e-3, 2.0e-3, BATCH_SIZES)
    cases = [SimulationCase(20.0, 100.0, Defect("outer", float(s), 0.1e-3)) for s in sizes]
    batch_wall, batch_cpu = _best_of(
        2, lambda: simulate_batch(bearing, cases, duration_s=1.0, fs_hz=FS_HZ, transient_s=0.0)
    )
    per_sim = batch_wall / BATCH_SIZES
    print(
        f"RK4, {BATCH_SIZES} sizes x 1 s in one call: {batch_wall:.2f} s wall "
        f"({1000 * per_sim:.1f} ms per simulation), {batch_cpu:.2f} s CPU"
    )
    ratio = ivp_wall / per_sim
    _target(ratio >= 300, f"batch: {ratio:.0f}x faster per simulation (>= 300x)")

    library = [
        SimulationCase(20.0, 100.0, Defect(race, float(s), 0.1e-3))
        for race in ("outer", "inner")
        for s in np.linspace(0.1e-3, 2.0e-3, 16)
    ]
    library_wall, _ = _best_of(
        1, lambda: simulate_batch(bearing, library, duration_s=1.0, fs_hz=FS_HZ)
    )
    print(
        f"signature workload, 16 sizes x 2 races x (1 s + 0.15 s transient): {library_wall:.2f} s"
    )
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
