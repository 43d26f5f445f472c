"""The integrator: analytic limits, convergence, reproducibility, the reference form."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import integrate

from model.bearing import (
    BearingGeometry,
    DynamicsParameters,
    ball_angles,
    ball_contact_forces,
    defect_gap,
    dynamics_parameters,
    equations_of_motion,
    fault_frequencies,
    get_bearing,
    integrate_batch,
    line_amplitude,
    simulate_batch,
    simulate_response,
    static_load_distribution,
)
from model.bearing.dynamics import MIN_LANES
from model.bearing.simulate import SimulationCase
from model.errors import ParameterError
from model.signal import amplitude_spectrum


def _zero_crossing_frequency(signal: np.ndarray, fs_hz: float) -> float:
    rising = np.flatnonzero((signal[:-1] < 0) & (signal[1:] >= 0))
    times = (rising + signal[rising] / (signal[rising] - signal[rising + 1])) / fs_hz
    return float(1.0 / np.mean(np.diff(times)))


@pytest.mark.parametrize(
    ("name", "load"), [("6305 (Patil 2010)", 100.0), ("6205-2RS JEM SKF", 1000.0)]
)
def test_small_oscillations_ring_at_the_linearised_natural_frequency(
    name: str, load: float
) -> None:
    geometry = get_bearing(name)
    equilibrium = static_load_distribution(geometry, load_n=load)
    expected_hz = math.sqrt(equilibrium.radial_stiffness_n_per_m / 3.0) / (2 * math.pi)
    # A barely turning shaft freezes the ball set; no damping; 0.5 % initial offset.
    case = SimulationCase(1e-4, load, damping_n_s_per_m=0.0)
    offset = 5e-3 * equilibrium.displacement_x_m
    result = simulate_response(
        geometry,
        case,
        duration_s=0.2,
        fs_hz=40_000.0,
        max_step_s=2e-6,
        transient_s=0.0,
        initial_state=[equilibrium.displacement_x_m + offset, 0.0, 0.0, 0.0],
    )
    measured = _zero_crossing_frequency(
        result.displacement_x - equilibrium.displacement_x_m, result.fs_hz
    )
    assert measured == pytest.approx(expected_hz, rel=0.02)


def test_equilibrium_start_stays_at_rest_without_a_defect_or_rotation(
    paper_bearing: BearingGeometry,
) -> None:
    result = simulate_response(
        paper_bearing, SimulationCase(1e-4, 100.0), duration_s=0.05, max_step_s=5e-6
    )
    equilibrium = static_load_distribution(paper_bearing, load_n=100.0)
    assert np.allclose(result.displacement_x, equilibrium.displacement_x_m, rtol=1e-6)
    assert np.max(np.abs(result.acceleration_x)) < 1e-3


@pytest.mark.parametrize(
    ("length_m", "finite_ball"), [(0.2e-3, True), (0.5e-3, True), (0.5e-3, False)]
)
def test_halving_the_step_changes_bpfo_harmonics_by_under_one_percent(
    paper_bearing: BearingGeometry, paper_case, length_m: float, finite_ball: bool
) -> None:
    case = paper_case("outer", length_m)
    coarse, fine = (
        simulate_response(
            paper_bearing, case, duration_s=1.0, finite_ball=finite_ball, max_step_deg=s
        )
        for s in (0.1, 0.05)
    )
    assert fine.time_step_s == pytest.approx(coarse.time_step_s / 2)
    bpfo = fault_frequencies(paper_bearing, shaft_speed_hz=20.0).bpfo_hz
    for result_a, result_b in ((coarse, fine),):
        spec = amplitude_spectrum(result_a.acceleration_x, fs_hz=result_a.fs_hz)
        freq, amp_a = spec.frequency_hz, spec.amplitude
        amp_b = amplitude_spectrum(result_b.acceleration_x, fs_hz=result_b.fs_hz).amplitude
        for k in range(1, 9):
            a = line_amplitude(freq, amp_a, k * bpfo, half_width_hz=1.5)
            b = line_amplitude(freq, amp_b, k * bpfo, half_width_hz=1.5)
            assert a == pytest.approx(b, rel=0.01), f"harmonic {k}"


@pytest.mark.parametrize("race", ["outer", "inner", "ball"])
def test_kernel_agrees_with_solve_ivp_on_the_reference_equations(
    paper_bearing: BearingGeometry,
    paper_case,  # type: ignore[no-untyped-def]
    race: str,
) -> None:
    case = paper_case(race, 0.5e-3)
    params = dynamics_parameters(paper_bearing, case, finite_ball=True)
    result = simulate_response(
        paper_bearing, case, duration_s=0.01, fs_hz=20_000.0, transient_s=0.0
    )
    state0 = [result.displacement_x[0], 0.0, result.displacement_y[0], 0.0]
    reference = integrate.solve_ivp(
        equations_of_motion,
        (0.0, result.time_s[-1]),
        state0,
        method="DOP853",
        t_eval=result.time_s,
        args=(params,),
        rtol=1e-8,
        atol=[1e-13, 1e-9, 1e-13, 1e-9],
        max_step=1.0 / 20_000.0,
    )
    scale = np.ptp(result.displacement_x)
    assert np.max(np.abs(reference.y[0] - result.displacement_x)) < 1e-3 * scale


def test_runs_are_bit_reproducible_and_batch_independent(
    paper_bearing: BearingGeometry, paper_case
) -> None:  # type: ignore[no-untyped-def]
    cases = [paper_case("outer", 0.5e-3), paper_case("inner", 1e-3), paper_case(None)]
    batch = simulate_batch(paper_bearing, cases, duration_s=0.3)
    again = simulate_batch(paper_bearing, cases, duration_s=0.3)
    alone = simulate_response(paper_bearing, cases[1], duration_s=0.3)
    for first, second in zip(batch, again, strict=True):
        assert np.array_equal(first.acceleration_x, second.acceleration_x)
        assert np.array_equal(first.displacement_y, second.displacement_y)
    assert np.array_equal(batch[1].acceleration_x, alone.acceleration_x)
    serial = simulate_batch(paper_bearing, cases, duration_s=0.3, n_threads=1)
    for threaded, single in zip(batch, serial, strict=True):
        assert np.array_equal(threaded.displacement_x, single.displacement_x)


def test_sets_run_as_lanes_give_the_one_set_kernels_bits(
    paper_bearing: BearingGeometry, paper_case
) -> None:  # type: ignore[no-untyped-def]
    # A batch of MIN_LANES or more sets of one ball and step count advances in lockstep
    # (the lane kernel); each set alone runs the one-set kernel. Every defect kind,
    # positions that put a ball in the defect at once, and two loads.
    cases = [paper_case(None)]
    for race in ("outer", "inner", "ball"):
        for length, position in ((0.3e-3, 0.0), (1e-3, 40.0), (2e-3, 200.0)):
            cases.append(paper_case(race, length, position))
    cases.append(replace(paper_case("inner", 0.5e-3), load_n=400.0))
    assert len(cases) >= MIN_LANES
    batch = simulate_batch(paper_bearing, cases, duration_s=0.1, n_threads=1)
    for case, result in zip(cases, batch, strict=True):
        alone = simulate_response(paper_bearing, case, duration_s=0.1)
        assert np.array_equal(result.acceleration_x, alone.acceleration_x)
        assert np.array_equal(result.displacement_y, alone.displacement_y)
    threaded = simulate_batch(paper_bearing, cases, duration_s=0.1, n_threads=2)
    for one, two in zip(batch, threaded, strict=True):
        assert np.array_equal(one.acceleration_y, two.acceleration_y)


def test_batch_may_mix_speeds(paper_bearing: BearingGeometry) -> None:
    slow = SimulationCase(10.0, 100.0)
    fast = SimulationCase(30.0, 100.0)
    results = simulate_batch(paper_bearing, [slow, fast], duration_s=0.2)
    # 0.1 deg of shaft rotation is 3x longer at a third of the speed.
    assert results[0].time_step_s > 2.0 * results[1].time_step_s
    assert all(r.n_samples == 4000 for r in results)


def _kernel_args(n: int = 1) -> dict[str, object]:
    return {
        "time_steps_s": [1e-5] * n,
        "steps_per_sample": [5] * n,
        "skip_steps": [0] * n,
        "n_samples": 10,
    }


PARAMS = DynamicsParameters(3.0, 200.0, 100.0, 8e9, 0.0, 7, 46.5)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ({"params": []}, "params"),
        ({"params": [1.0]}, "params"),
        ({"initial_states": [[0.0, 0.0, 0.0]]}, "initial_states"),
        ({"time_steps_s": [0.0]}, "time_steps_s"),
        ({"time_steps_s": [1e-5, 1e-5]}, "time_steps_s"),
        ({"steps_per_sample": [0]}, "steps_per_sample"),
        ({"skip_steps": [-1]}, "skip_steps"),
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": 2.5}, "n_samples"),
        ({"n_threads": 0}, "n_threads"),
    ],
)
def test_integrate_batch_rejects_invalid_arguments(args: dict[str, object], match: str) -> None:
    call: dict[str, object] = {
        "params": [PARAMS],
        "initial_states": [[4e-6, 0, 0, 0]],
        **_kernel_args(),
    }
    call.update(args)
    with pytest.raises(ParameterError, match=match):
        integrate_batch(**call)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass_kg", 0.0),
        ("damping_n_s_per_m", -1.0),
        ("load_n", 0.0),
        ("load_deflection_factor_n_m15", -8e9),
        ("clearance_m", -1e-6),
        ("n_balls", 2),
        ("cage_speed_rad_s", math.nan),
        ("defect_mode", 3),
        ("defect_width_rad", -0.1),
        ("defect_depth_m", -1e-6),
    ],
)
def test_dynamics_parameters_reject_invalid_fields(field: str, value: object) -> None:
    fields = {
        "mass_kg": 3.0,
        "damping_n_s_per_m": 200.0,
        "load_n": 100.0,
        "load_deflection_factor_n_m15": 8e9,
        "clearance_m": 0.0,
        "n_balls": 7,
        "cage_speed_rad_s": 46.5,
        field: value,
    }
    with pytest.raises(ParameterError, match=field):
        DynamicsParameters(**fields)  # type: ignore[arg-type]


def test_reference_functions_reject_invalid_arguments() -> None:
    with pytest.raises(ParameterError, match="params"):
        equations_of_motion(0.0, np.zeros(4), None)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="state"):
        equations_of_motion(0.0, np.zeros(3), PARAMS)
    with pytest.raises(ParameterError, match="params"):
        defect_gap(0.0, "params")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="params"):
        ball_angles(0.0, 7)  # type: ignore[arg-type]
    angles = np.zeros(7)
    with pytest.raises(ParameterError, match="load_deflection_factor_n_m15"):
        ball_contact_forces(1e-6, 0.0, angles, load_deflection_factor_n_m15=0.0, clearance_m=0.0)
    with pytest.raises(ParameterError, match="clearance_m"):
        ball_contact_forces(1e-6, 0.0, angles, load_deflection_factor_n_m15=8e9, clearance_m=-1.0)


def test_inner_race_defect_turns_with_the_shaft(paper_bearing: BearingGeometry, paper_case) -> None:  # type: ignore[no-untyped-def]
    params = dynamics_parameters(paper_bearing, paper_case("inner", 1e-3), finite_ball=False)
    freqs = fault_frequencies(paper_bearing, shaft_speed_hz=20.0)
    # Every ball crosses the defect at BPFI: count dip entries over one second.
    t = np.arange(0.0, 1.0, 2e-6)
    inside = np.any(defect_gap(t, params) > 0.0, axis=-1)
    entries = np.count_nonzero(inside[1:] & ~inside[:-1]) + int(inside[0])
    assert entries == pytest.approx(freqs.bpfi_hz, abs=1.0)
    # At t = 0 the defect (centre at 0 rad) sits under ball 0, which is at 0 rad.
    assert defect_gap(0.0, params)[0] == pytest.approx(params.defect_depth_m)
