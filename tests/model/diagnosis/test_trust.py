"""Verdicts to trust: record quality, machine lines, wrong speeds, one consistent result."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bcm_synthetic import fault_orders_of, impulse_train_record, ramp_angle

from model.bearing import BearingGeometry, fault_frequencies, get_bearing
from model.diagnosis import diagnose
from model.diagnosis.calibration import (
    _fault_train,
    bank_record,
    calibrated_confidence,
    fit_calibration,
)
from model.diagnosis.classify import _diagnose
from model.signal.quality import QualityMonitor

FS = 12_000.0
B6203 = "6203-2RS JEM SKF"
B6205 = "6205-2RS JEM SKF"


def _ring(fs: float, f_res: float, zeta: float = 0.05) -> np.ndarray:
    t = np.arange(int(fs * 8 / (zeta * f_res))) / fs
    wn = 2 * np.pi * f_res
    return np.exp(-zeta * wn * t) * np.sin(wn * np.sqrt(1 - zeta * zeta) * t)


def _machine_with_lines(
    rng: np.random.Generator, fr: float, orders: list[float], *, duration_s: float = 10.0
) -> np.ndarray:
    """A healthy machine: noise, strong shaft harmonics, and a resonance's noise
    modulated at each of ``orders`` (with two harmonics each), so that these show in
    the envelope spectrum as line families of their own."""
    n = int(FS * duration_s)
    t = np.arange(n) / FS
    x = rng.standard_normal(n)
    for m in range(1, 10):
        x += 3.0 / m * np.sin(2 * np.pi * m * fr * t + m)
    carrier = np.convolve(rng.standard_normal(n), _ring(FS, 3000.0))[:n]
    carrier /= np.std(carrier)
    mod = np.ones(n)
    for o in orders:
        for h in (1, 2, 3):
            mod += 0.5 / h * np.cos(2 * np.pi * h * o * fr * t + h)
    return x + 2.0 * carrier * mod


def test_shaft_harmonics_on_a_bearing_with_bsf_near_two_orders_are_healthy(rng) -> None:
    # 6203: 2 x BSF = 3.99 f_r, BPFO = 3.05 f_r, BPFI = 4.95 f_r; the envelope holds
    # the shaft harmonics (the resonance is modulated at 1 x and its harmonics).
    fr = 1797 / 60.0
    x = _machine_with_lines(rng, fr, [1.0])
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6203), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert d.verdict in ("healthy", "no_call"), d.notes
    assert d.verdict != "healthy" or d.confidence > 0.5


def test_a_line_family_at_5_6_orders_is_not_a_fault(rng) -> None:
    fr = 1797 / 60.0
    x = _machine_with_lines(rng, fr, [5.6])
    for bearing in (B6203, B6205):
        d = diagnose(
            x,
            fs_hz=FS,
            geometry=get_bearing(bearing),
            shaft_speed_hz=1797.0 / 60.0,
            model_matching=False,
        )
        assert d.verdict in ("healthy", "no_call"), (bearing, d.verdict, d.notes)


def test_lines_at_many_orders_are_no_better_than_decoys(rng) -> None:
    # Line families at several non-fault orders: whatever a fault comb catches of
    # them, combs at other orders catch as much.
    fr = 1797 / 60.0
    x = _machine_with_lines(rng, fr, [2.3, 3.7, 4.4, 6.2, 7.1])
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6205), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert d.verdict in ("healthy", "no_call"), (d.verdict, d.notes)


def test_a_fault_beats_its_decoys(rng) -> None:
    fr = 1797 / 60.0
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=fault_orders_of(B6205)["outer"] * fr * 0.99,
        snr_db=-10.0,
        jitter=0.01,
    )
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6205), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert d.verdict == "outer"
    assert d.decoy_p["outer"] <= 0.05
    assert d.confidence > 0.5


def test_nominal_speed_half_off_without_a_shaft_line_gives_no_confident_call(rng) -> None:
    # An outer-race train at the true speed, announced at 1.5 x that speed: no shaft
    # line confirms the nominal value.
    fr = 1200 / 60.0
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=fault_orders_of(B6205)["outer"] * fr,
        snr_db=-5.0,
        jitter=0.01,
    )
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6205), shaft_speed_hz=1800.0 / 60.0, model_matching=False
    )
    assert "speed_unconfirmed" in d.quality.flags
    # "confident" as the evaluation counts it: at 0.9 and above
    assert d.verdict == "no_call" or d.confidence < 0.9


def _outer_race_on_a_ramp(
    rng, fr_start: float, fr_end: float, *, duration_s: float = 10.0, fs_hz: float = FS
) -> np.ndarray:
    """An outer-race defect struck at BPFO's order of shaft angle, on a shaft whose
    speed moves linearly from ``fr_start`` to ``fr_end``; shaft harmonics."""
    t, angle = ramp_angle(
        fs_hz=fs_hz, duration_s=duration_s, fr_start_hz=fr_start, fr_end_hz=fr_end
    )
    n = t.size
    order = fault_orders_of(B6205)["outer"]
    strikes = 2 * np.pi * np.arange(1, int(angle[-1] * order / (2 * np.pi))) / order
    at = np.interp(strikes, angle, t) + rng.normal(0.0, 0.005 / (order * fr_start), strikes.size)
    impacts = np.zeros(n)
    np.add.at(impacts, np.clip(np.rint(at * fs_hz).astype(int), 0, n - 1), 1.0)
    ring = _ring(fs_hz, 3000.0)
    n_fft = n + ring.size
    y = np.fft.irfft(np.fft.rfft(impacts, n_fft) * np.fft.rfft(ring, n_fft), n_fft)[:n]
    x = rng.standard_normal(n) + y * np.sqrt(10 ** (-5 / 10) / np.mean(y**2))
    for m in range(1, 6):
        x += 0.3 / m * np.sin(m * angle + m)
    return x


def test_a_speed_that_changes_during_the_record_is_tracked_in_shaft_angle(rng) -> None:
    # +/- 10 % around 25 Hz: the fault's lines smear over more than any slip window and,
    # read as steady, the record says "healthy". Resampled at equal steps of the angle
    # its once-per-turn line gives, it holds the fault again, found as on a steady shaft.
    steady, ramp = (
        diagnose(
            _outer_race_on_a_ramp(rng, *speeds),
            fs_hz=FS,
            geometry=get_bearing(B6205),
            shaft_speed_hz=25.0,
            model_matching=False,
        )
        for speeds in ((25.0, 25.0), (22.5, 27.5))
    )
    assert steady.verdict == "outer"
    assert not {"order_tracked", "speed_varying"} & set(steady.quality.flags)
    assert ramp.verdict == "outer"
    assert ramp.confidence > 0.5
    assert "order_tracked" in ramp.quality.flags
    assert ramp.quality.ok
    details = ramp.quality.details
    assert details["min_speed_hz"] < 23.5 < 26.5 < details["max_speed_hz"]
    assert ramp.shaft_speed_hz == pytest.approx(25.0, rel=0.01)
    assert "resampled at equal shaft-angle steps" in ramp.notes[0]


def test_a_changing_speed_that_is_not_tracked_gives_no_verdict(rng) -> None:
    # The same record read without the angle resampling: its speed range is flagged and
    # no verdict is given, instead of the "healthy" its smeared lines would read.
    d = _diagnose(
        _outer_race_on_a_ramp(rng, 22.5, 27.5),
        fs_hz=FS,
        geometry=get_bearing(B6205),
        shaft_speed_hz=25.0,
        load_n=None,
        model_matching=False,
        signature_store=None,
        order_tracking=False,
    )
    assert d.verdict == "no_call"
    assert "speed_varying" in d.quality.flags
    assert not d.quality.ok


def test_a_record_read_in_blocks_is_followed_over_all_of_them(rng) -> None:
    # 48 s at 12 kHz is read in two blocks of 24 s. The first alone holds half of a
    # +/- 10 % ramp (under the flag's 10 %); the speed is followed over both blocks, and
    # the ramp is flagged (a record that long is not tracked). Steady, it is found.
    verdicts = {}
    for speeds in ((25.0, 25.0), (22.5, 27.5)):
        d = diagnose(
            _outer_race_on_a_ramp(rng, *speeds, duration_s=48.0),
            fs_hz=FS,
            geometry=get_bearing(B6205),
            shaft_speed_hz=25.0,
            model_matching=False,
        )
        assert any("analysed in 2 blocks" in note for note in d.notes)
        verdicts[speeds] = (d.verdict, "speed_varying" in d.quality.flags)
    assert verdicts == {(25.0, 25.0): ("outer", False), (22.5, 27.5): ("no_call", True)}


def test_one_record_indistinguishable_from_shaft_order_says_so(rng) -> None:
    # 1 s at 1797 rpm on a 6203: BPFI = 4.947 f_r is 1.6 Hz from 5 f_r with 3.7 Hz bins.
    fr = 1797 / 60.0
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=1.0,
        rate_hz=fault_orders_of(B6203)["inner"] * fr,
        snr_db=0.0,
        modulation_hz=fr,
        modulation_depth=0.8,
    )
    t = np.arange(x.size) / FS
    for m in (1, 2, 3):
        x = x + 2.0 * x.std() / m * np.sin(2 * np.pi * m * fr * t)
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6203), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert d.speed_refined
    assert d.verdict == "no_call"
    assert "inner" in d.weak
    assert any("cannot tell them apart" in n for n in d.notes)


@pytest.mark.parametrize(
    ("make", "flag"),
    [
        (lambda rng, n: np.zeros(n), "flat_line"),
        (lambda rng, n: np.full(n, 2.5), "dc_only"),
        (
            lambda rng, n: np.float32(3e38) * np.tanh(rng.standard_normal(n)).astype(np.float32),
            "extreme_values",
        ),
        (lambda rng, n: rng.standard_normal(n) * 1e-39, "extreme_values"),
        (lambda rng, n: np.clip(rng.standard_normal(n) * 3.0, -1.0, 1.0), "clipped"),
        (
            lambda rng, n: np.repeat(rng.standard_normal(n // 64), 64)[:n],
            "stuck_values",
        ),
    ],
)
def test_broken_records_get_their_flag_and_no_verdict(rng, make, flag: str) -> None:
    x = make(rng, int(FS * 10))
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6205), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert flag in d.quality.flags
    assert not d.quality.ok
    assert d.verdict == "no_call"
    assert d.confidence == 0.0
    assert d.to_dict()["quality"]["flags"] == list(d.quality.flags)


def test_spiky_record_is_flagged(rng) -> None:
    x = rng.standard_normal(int(FS * 10))
    x[rng.choice(x.size, 200, replace=False)] = 80.0
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(B6205), shaft_speed_hz=1797.0 / 60.0, model_matching=False
    )
    assert "spikes" in d.quality.flags
    assert d.verdict != "outer" and d.verdict != "inner"


def test_clean_noise_and_impacts_raise_no_flag(rng) -> None:
    x = impulse_train_record(rng, fs_hz=FS, duration_s=10.0, rate_hz=107.0, snr_db=0.0)
    monitor = QualityMonitor(fs_hz=FS)
    for block in np.array_split(x, 3):
        monitor(block)
    assert monitor.result().flags == ()


def test_quantised_record_is_not_clipped(rng) -> None:
    # A low-level signal on a 16-bit converter: few levels, the top one populated,
    # but no pile-up on it.
    x = np.rint(rng.standard_normal(int(FS * 5)) * 3.0)
    monitor = QualityMonitor(fs_hz=FS)
    monitor(x)
    assert "clipped" not in monitor.result().flags


def test_sampling_rate_too_low_is_a_flag_not_an_error(rng) -> None:
    x = rng.standard_normal(2000)
    d = diagnose(
        x,
        fs_hz=200.0,
        geometry=get_bearing(B6205),
        shaft_speed_hz=1797.0 / 60.0,
        model_matching=False,
    )
    assert d.verdict == "no_call"
    assert "fs_too_low" in d.quality.flags
    assert d.quality.details["required_fs_hz"] > 200.0


def _records(seed: int):
    """A mix of healthy, faulty and line-rich synthetic records."""
    rng = np.random.default_rng(seed)
    fr = 1797 / 60.0
    orders = fault_orders_of(B6205)
    for i in range(8):
        kind = ("healthy", "outer", "inner", "lines")[i % 4]
        if kind in ("outer", "inner"):
            x = impulse_train_record(
                rng,
                fs_hz=FS,
                duration_s=5.0,
                rate_hz=orders[kind] * fr,
                snr_db=float(rng.uniform(-15, 0)),
                modulation_hz=fr if kind == "inner" else 0.0,
                modulation_depth=0.8,
            )
        elif kind == "lines":
            x = _machine_with_lines(rng, fr, list(rng.uniform(1.5, 8.0, 3)), duration_s=5.0)
        else:
            x = rng.standard_normal(int(FS * 5))
        yield x


@pytest.mark.parametrize("model_matching", [False, True])
def test_verdict_evidence_confidence_and_match_agree(model_matching: bool) -> None:
    geometry = get_bearing(B6205)
    for x in _records(7):
        d = diagnose(
            x,
            fs_hz=FS,
            geometry=geometry,
            shaft_speed_hz=1797.0 / 60.0,
            model_matching=model_matching,
        )
        families = {e.family for e in d.evidence}
        assert 0.0 <= d.confidence <= 1.0
        if d.verdict in ("outer", "inner", "ball"):
            # the called family's lines are listed, and it is not one left out as weak
            assert d.verdict in families
            assert d.verdict not in d.weak
            assert d.significance[d.verdict] >= 3.0
        if d.verdict == "no_call":
            assert d.confidence == 0.0
        # no listed line belongs to a family that does not count
        assert not families & set(d.weak)
        if model_matching:
            assert set(d.signature_match) == {"healthy", "outer", "inner", "ball"}
            assert math.isclose(sum(d.signature_match.values()), 1.0, rel_tol=1e-9)
        else:
            assert d.signature_match == {}


def test_calibration_bank_reproduces_from_its_seed() -> None:
    a = bank_record(123, 4)
    b = bank_record(123, 4)
    c = bank_record(124, 4)
    assert np.array_equal(a.samples, b.samples)
    assert (a.label, a.rpm, a.fs_hz, a.geometry) == (b.label, b.rpm, b.fs_hz, b.geometry)
    assert a.samples.shape != c.samples.shape or not np.array_equal(a.samples, c.samples)


def test_bank_spans_near_integer_orders_and_wrong_speeds() -> None:
    records = [bank_record(5, i) for i in range(60)]
    near = 0
    for r in records:
        ff = fault_frequencies(r.geometry, shaft_speed_hz=1.0)
        orders = (ff.bpfo_hz, ff.bpfi_hz, 2 * ff.bsf_hz)
        near += min(abs(o - round(o)) for o in orders) < 0.03
    assert near >= 10
    assert any(abs(r.rpm / r.true_rpm - 1) > 0.25 for r in records)
    assert {r.label for r in records} == {"healthy", "outer", "inner", "ball"}
    # faults from below what an envelope can show to well above the noise
    snr = [r.snr_db for r in records if r.label != "healthy"]
    assert min(snr) < -25.0 and max(snr) > 0.0


@pytest.mark.parametrize("refined", [True, False])
@pytest.mark.parametrize("revolutions", [20.0, 200.0, 2000.0])
def test_finding_nothing_is_never_near_certain_health(refined, revolutions) -> None:
    # the bank holds faults too weak to see, so "no fault found" cannot reach 0.9
    c = calibrated_confidence(
        "healthy", {"outer": 0.0, "inner": 0.0}, speed_refined=refined, n_revolutions=revolutions
    )
    assert 0.3 < c < 0.9


def test_ball_defects_meet_the_races_only_in_some_cage_turns() -> None:
    g = BearingGeometry(name="t", n_balls=9, ball_diameter_m=7.94e-3, pitch_diameter_m=39.04e-3)
    rng = np.random.default_rng(0)
    fs, n = 20000.0, 100000
    x = _fault_train(rng, "ball", g, 25.0, fs, n)
    ftf = fault_frequencies(g, shaft_speed_hz=25.0).ftf_hz
    turn_s = 1.0 / ftf
    energy = [
        float(np.sum(x[int(k * turn_s * fs) : int((k + 1) * turn_s * fs)] ** 2))
        for k in range(int(n / fs / turn_s))
    ]
    assert min(energy) < 0.05 * max(energy)


def test_fit_calibration_recovers_a_known_logistic_model() -> None:
    rng = np.random.default_rng(3)
    x = np.column_stack([np.ones(4000), rng.normal(size=4000), rng.uniform(0, 2, 4000)])
    w_true = np.array([-0.5, 2.0, 1.0])
    p = 1 / (1 + np.exp(-(x @ w_true)))
    y = rng.random(4000) < p
    w = fit_calibration(x, y)
    assert np.allclose(w, w_true, atol=0.2)


def test_confidence_is_zero_for_no_call_and_monotone_in_significance() -> None:
    kw = {"speed_refined": True, "n_revolutions": 300.0, "decoy_p": 0.01}
    assert calibrated_confidence("no_call", {}, **kw) == 0.0
    c = [calibrated_confidence("outer", {"outer": s}, **kw) for s in (4.0, 40.0, 400.0, 4000.0)]
    # flat while the bank's share of right calls is (below ~100), rising beyond
    assert 0.0 < c[0] <= c[1] < c[2] < c[3] < 1.0
    # a runner-up family changes nothing once the winner is chosen
    with_runner_up = calibrated_confidence("outer", {"outer": 400.0, "inner": 300.0}, **kw)
    assert with_runner_up == c[2]


def _coincident(race: str) -> BearingGeometry:
    """Nine balls at a ball-to-pitch ratio of 2 / (Z - 2) (BPFO = 2 x BSF exactly) or
    2 / (Z + 2) (BPFI = 2 x BSF exactly)."""
    z, pitch_m = 9, 0.039
    ratio = 2.0 / (z - 2) if race == "outer" else 2.0 / (z + 2)
    return BearingGeometry(
        name=f"{race}=2bsf", n_balls=z, ball_diameter_m=ratio * pitch_m, pitch_diameter_m=pitch_m
    )


def _diagnosed_train(label: str, seed: int, race: str):  # type: ignore[no-untyped-def]
    """The diagnosis of a 5 s bank-style fault train at 0 dB on that bearing, 25 Hz."""
    fr, fs = 25.0, 25_600.0
    rng = np.random.default_rng(seed)
    n = int(5.0 * fs)
    y = _fault_train(rng, label, _coincident(race), fr, fs, n)
    x = rng.standard_normal(n) + y / np.sqrt(np.mean(y**2))
    return diagnose(
        x, fs_hz=fs, geometry=_coincident(race), shaft_speed_hz=fr, model_matching=False
    )


def test_the_coincident_bearings_have_a_race_order_equal_to_two_bsf() -> None:
    outer = fault_frequencies(_coincident("outer"), shaft_speed_hz=25.0)
    inner = fault_frequencies(_coincident("inner"), shaft_speed_hz=25.0)
    assert outer.bpfo_hz == pytest.approx(2.0 * outer.bsf_hz, rel=1e-12)
    assert inner.bpfi_hz == pytest.approx(2.0 * inner.bsf_hz, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("race", ["outer", "inner"])
def test_a_ball_fault_on_a_race_comb_s_carriers_is_told_by_its_cage_modulation(
    race: str, seed: int
) -> None:
    # Both combs rest on the same lines; on the outer-race bearing the outer comb's six
    # harmonics out-score the ball comb's three, but only the ball's +/- FTF sidebands
    # stand out.
    d = _diagnosed_train("ball", seed, race)
    assert d.verdict == "ball", d.notes


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("race", ["outer", "inner"])
def test_a_race_fault_on_that_bearing_stays_a_race_fault(race: str, seed: int) -> None:
    d = _diagnosed_train(race, seed, race)
    assert d.verdict == race, d.notes


@pytest.mark.parametrize(("seed", "index"), [(1, 3923), (1, 1479)])
def test_the_simulated_signatures_decide_between_two_families_that_both_count(
    seed: int, index: int
) -> None:
    # Bank records (an outer-race fault, clean or with knocks) on which the outer and the
    # ball combs both count and neither leads: the lines alone are contradictory, and
    # the simulated signatures of the bearing match the outer-race defect.
    r = bank_record(seed, index)
    assert r.label == "outer"
    kw = {"fs_hz": r.fs_hz, "geometry": r.geometry, "shaft_speed_hz": r.rpm / 60.0}
    lines_only = diagnose(r.samples, model_matching=False, **kw)
    assert lines_only.verdict == "no_call"
    assert any("contradictory evidence: outer and ball" in n for n in lines_only.notes)
    matched = diagnose(r.samples, model_matching=True, **kw)
    assert matched.verdict == "outer"
    assert "outer and ball both present; signature match chose outer" in matched.notes
    assert matched.signature_match["outer"] > 2 * matched.signature_match["ball"]
