"""The simulator runs of one speed node, reduced to signatures.

Per load, the healthy bearing and every (hypothesis, size) are simulated in batched
``model.bearing.simulate_batch`` calls for a fixed number of shaft turns, and each
defective run minus the healthy one is reduced to its pattern (``patterns``, all
sizes of one load and hypothesis in one pass).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from model.bearing.contact import load_deflection_factor, static_load_distribution
from model.bearing.geometry import BearingGeometry
from model.bearing.kinematics import fault_frequencies
from model.bearing.simulate import (
    Defect,
    SimulationCase,
    effective_defect_depth,
    simulate_batch,
)
from model.diagnosis.signatures.library import DEFECT_DEPTH_M, HYPOTHESES, Signature
from model.diagnosis.signatures.pattern import highpass_hz, patterns

# Largest simulator output held at once (cases x 4 rows x samples, float64), bytes:
# at usual speeds a whole library (102 runs of 8 turns, some 35 MB) in one call, so
# that each thread advances half of it as lanes (the lane kernel's per-step work
# costs more per lane in smaller blocks).
SIM_CHUNK_BYTES = 64 * 2**20

# Simulated record: revolutions kept for the pattern, after the start-up transient.
# Six revolutions separate lines f_r apart by six bins (Hann main lobe: 2 bins);
# two revolutions (>= 2 decay times of the rotor mode at usual speeds) settle the start.
N_REVOLUTIONS_KEPT = 6
N_REVOLUTIONS_SETTLE = 2
# Sampling rate of the simulated record: 1800 samples per shaft turn, i.e. two of the
# simulator's 0.1-degree RK4 steps per sample (the fewest steps for that step size),
# 54 kHz at 30 Hz; impact durations scale with 1 / f_r, so resolution in turns is what
# matters. Not below 20 kHz, so the band above the rotor mode is kept at low speed.
FS_PER_SHAFT_TURN = 1800.0
MIN_SIM_FS_HZ = 20_000.0


def simulate_signatures(
    geometry: BearingGeometry,
    shaft_speed_hz: float,
    loads_n: tuple[float, ...],
    sizes_mm: tuple[float, ...],
) -> tuple[Signature, ...]:
    """Run the batch and reduce every defective run to its signature."""
    ff = fault_frequencies(geometry, shaft_speed_hz=shaft_speed_hz)
    orders = {
        # Outer: sidebands read at +/- f_r too; the model predicts none there.
        "outer": (ff.bpfo_hz / shaft_speed_hz, 1.0),
        "inner": (ff.bpfi_hz / shaft_speed_hz, 1.0),
        "ball": (2.0 * ff.bsf_hz / shaft_speed_hz, ff.ftf_hz / shaft_speed_hz),
    }
    plan: list[tuple[float, str | None, float]] = []
    for load in loads_n:
        plan.append((load, None, 0.0))
        plan.extend((load, h, size) for h in HYPOTHESES for size in sizes_mm)
    fs_hz, _, duration_s = _record_length(shaft_speed_hz)
    responses = _simulate_cases(geometry, shaft_speed_hz, plan, duration_s=duration_s, fs_hz=fs_hz)
    healthy = {load: responses[i] for i, (load, hyp, _) in enumerate(plan) if hyp is None}
    # The sizes of one (load, hypothesis) share the lines and the high-pass: one pass.
    groups: dict[tuple[float, str], list[int]] = {}
    for i, (load, hyp, _) in enumerate(plan):
        if hyp is not None:
            groups.setdefault((load, hyp), []).append(i)

    def reduce(key: tuple[float, str]) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        load, hyp = key
        fault_order, mod_order = orders[hyp]
        base = healthy[load]
        return patterns(
            np.stack([responses[i].accel - base.accel for i in groups[key]]),
            fs_hz=fs_hz,
            fault_hz=fault_order * shaft_speed_hz,
            modulation_hz=mod_order * shaft_speed_hz,
            highpass_hz=highpass_hz(base.natural_hz, fs_hz, fault_order * shaft_speed_hz),
        )

    # The filters and transforms release the GIL: the groups share the cores.
    with ThreadPoolExecutor(max_workers=min(len(groups), os.cpu_count() or 1)) as pool:
        rows = dict(zip(groups, pool.map(reduce, groups), strict=True))
    reduced = {
        i: row for key, members in groups.items() for i, row in zip(members, rows[key], strict=True)
    }
    out: list[Signature] = []
    for i, (load, hyp, size) in enumerate(plan):
        if hyp is None:
            continue
        fault_order, mod_order = orders[hyp]
        harmonics, sidebands = reduced[i]
        length_m = size * 1e-3
        out.append(
            Signature(
                hypothesis=hyp,
                size_mm=size,
                depth_mm=DEFECT_DEPTH_M * 1e3,
                load_n=load,
                fault_order=fault_order,
                modulation_order=mod_order,
                harmonics=harmonics,
                sidebands=sidebands,
                pulse_duration_s=length_m
                / _relative_surface_speed_m_s(geometry, hyp, shaft_speed_hz),
                ball_drop_m=effective_defect_depth(
                    geometry,
                    Defect(race=hyp, length_m=length_m, depth_m=DEFECT_DEPTH_M),  # type: ignore[arg-type]
                    finite_ball=True,
                ),
                deflection_m=healthy[load].max_deflection_m,
            )
        )
    return tuple(out)


def _record_length(shaft_speed_hz: float) -> tuple[float, float, float]:
    """Sampling rate, settling time and whole simulated time (s) of a node: fixed turns."""
    fs_hz = max(MIN_SIM_FS_HZ, FS_PER_SHAFT_TURN * shaft_speed_hz)
    settle_s = N_REVOLUTIONS_SETTLE / shaft_speed_hz
    return fs_hz, settle_s, settle_s + N_REVOLUTIONS_KEPT / shaft_speed_hz


@dataclass(frozen=True)
class _Response:
    accel: np.ndarray  # (n,) acceleration along the load, m/s^2
    max_deflection_m: float  # static deflection of the most loaded ball, m
    natural_hz: float  # small-oscillation rotor-bearing mode along the load, Hz


def _simulate_cases(
    geometry: BearingGeometry,
    shaft_speed_hz: float,
    plan: Sequence[tuple[float, str | None, float]],
    *,
    duration_s: float,
    fs_hz: float,
) -> list[_Response]:
    """The plan's responses, simulated in chunks; the seam the tests count.

    The settling revolutions are integrated by the simulator and dropped
    (``transient_s``), so the returned responses are the kept part only. Each
    ``simulate_batch`` call holds at most :data:`SIM_CHUNK_BYTES` of output, and only
    the acceleration along the load is kept of it.
    """
    cases = [
        SimulationCase(
            shaft_speed_hz=shaft_speed_hz,
            load_n=load,
            defect=None
            if hyp is None
            else Defect(race=hyp, length_m=size * 1e-3, depth_m=DEFECT_DEPTH_M),  # type: ignore[arg-type]
        )
        for load, hyp, size in plan
    ]
    settle_s = N_REVOLUTIONS_SETTLE / shaft_speed_hz
    n_samples = round((duration_s - settle_s) * fs_hz)
    n_calls = -(-len(cases) // max(1, SIM_CHUNK_BYTES // (4 * 8 * n_samples)))
    per_call = -(-len(cases) // n_calls)
    accels: list[np.ndarray] = []
    for start in range(0, len(cases), per_call):
        results = simulate_batch(
            geometry,
            cases[start : start + per_call],
            duration_s=duration_s - settle_s,
            fs_hz=fs_hz,
            transient_s=settle_s,
            finite_ball=True,
        )
        accels.extend(np.array(r.acceleration_x, dtype=float) for r in results)
        del results
    k = load_deflection_factor(geometry)
    statics: dict[float, tuple[float, float]] = {}
    for case in cases:
        if case.load_n not in statics:
            dist = static_load_distribution(geometry, load_n=case.load_n)
            deflection = (dist.max_ball_load_n / k) ** (2.0 / 3.0)
            natural = math.sqrt(dist.radial_stiffness_n_per_m / case.rotor_mass_kg) / (2 * math.pi)
            statics[case.load_n] = (deflection, natural)
    return [
        _Response(
            accel=accel,
            max_deflection_m=statics[c.load_n][0],
            natural_hz=statics[c.load_n][1],
        )
        for accel, c in zip(accels, cases, strict=True)
    ]


def _relative_surface_speed_m_s(
    geometry: BearingGeometry, hypothesis: str, shaft_speed_hz: float
) -> float:
    """Speed of the rolling contact over the defective surface (pure rolling), m/s."""
    gamma = geometry.ball_diameter_m * math.cos(geometry.contact_angle_rad)
    gamma /= geometry.pitch_diameter_m
    omega = 2.0 * math.pi * shaft_speed_hz
    omega_cage = 0.5 * omega * (1.0 - gamma)
    if hypothesis == "outer":
        return omega_cage * 0.5 * geometry.pitch_diameter_m * (1.0 + gamma)
    if hypothesis == "inner":
        return (omega - omega_cage) * 0.5 * geometry.pitch_diameter_m * (1.0 - gamma)
    # Ball defect: the ball surface spins at omega_spin r relative to both races.
    omega_spin = omega * geometry.pitch_diameter_m / (2.0 * geometry.ball_diameter_m)
    omega_spin *= 1.0 - gamma**2
    return omega_spin * 0.5 * geometry.ball_diameter_m
