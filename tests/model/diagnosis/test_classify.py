"""diagnose: known answers on synthetic records, shaft-line guard, speed error, validation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bcm_synthetic import fault_orders_of, impulse_train_record

from model.bearing import BearingGeometry, fault_frequencies, get_bearing
from model.diagnosis import ALGORITHM_VERSION, Diagnosis, diagnose
from model.errors import ParameterError

FS = 12_000.0
# Stated detection limit: impulsive part 15 dB below the white noise (0-6 kHz).
SNR_DB = -15.0
BEARINGS = ("6205-2RS JEM SKF", "6203-2RS JEM SKF")


def _fault_record(rng, bearing: str, rpm: float, family: str, snr_db: float = SNR_DB):
    fr = rpm / 60.0
    orders = fault_orders_of(bearing)
    # Slip: the cage lags, so BPFO falls and BPFI rises against kinematics.
    rate = orders[family] * fr * (0.99 if family == "outer" else 1.005)
    return impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=rate,
        snr_db=snr_db,
        modulation_hz=fr if family == "inner" else 0.0,
        modulation_depth=0.8,
        jitter=0.01,
    )


@pytest.mark.parametrize("bearing", BEARINGS)
@pytest.mark.parametrize("rpm", [900.0, 1800.0])
@pytest.mark.parametrize("family", ["outer", "inner"])
def test_impulse_train_in_noise_is_diagnosed(rng, bearing: str, rpm: float, family: str) -> None:
    x = _fault_record(rng, bearing, rpm, family)
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(bearing), shaft_speed_hz=rpm / 60.0, model_matching=False
    )
    assert d.verdict == family
    # calibrated: more likely right than wrong at the stated detection limit
    assert d.confidence > 0.5
    lines = [e for e in d.evidence if e.family == family]
    assert len(lines) >= 2
    key = "bpfo_hz" if family == "outer" else "bpfi_hz"
    for e in lines:
        assert abs(e.found_hz - e.harmonic * d.fault_frequencies_hz[key]) < 0.05 * e.expected_hz


@pytest.mark.parametrize("bearing", BEARINGS)
@pytest.mark.parametrize("rpm", [900.0, 1800.0])
def test_ball_fault_in_noise_is_diagnosed(rng, bearing: str, rpm: float) -> None:
    # Impacts at 2 x BSF (a ball strikes both races once per spin), modulated at the
    # cage rate, 10 dB below the noise, with shaft lines.
    fr = rpm / 60.0
    orders = fault_orders_of(bearing)
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=orders["ball"] * fr * 0.99,
        snr_db=-10.0,
        modulation_hz=orders["ftf"] * fr,
        modulation_depth=0.8,
        jitter=0.01,
    )
    t = np.arange(x.size) / FS
    x = x + x.std() * (0.3 * np.sin(2 * np.pi * fr * t) + 0.15 * np.sin(4 * np.pi * fr * t))
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(bearing), shaft_speed_hz=rpm / 60.0, model_matching=False
    )
    assert d.verdict == "ball"


@pytest.mark.parametrize("bearing", BEARINGS)
def test_plain_noise_is_healthy(rng, bearing: str) -> None:
    d = diagnose(
        rng.standard_normal(int(FS * 10)),
        fs_hz=FS,
        geometry=get_bearing(bearing),
        shaft_speed_hz=1750.0 / 60.0,
        model_matching=False,
    )
    assert d.verdict == "healthy"
    assert d.evidence == ()


def test_too_short_a_record_is_no_call_not_healthy(rng) -> None:
    # 0.25 s at 1800 rpm: 7.5 revolutions.
    d = diagnose(
        rng.standard_normal(3000),
        fs_hz=FS,
        geometry=get_bearing(BEARINGS[0]),
        shaft_speed_hz=1800.0 / 60.0,
        model_matching=False,
    )
    assert d.verdict == "no_call"
    assert any("too short" in n for n in d.notes)


def test_impulse_train_at_a_shaft_harmonic_is_no_fault(rng) -> None:
    # 3 f_r is 1.7 % from the 6203's BPFO (3.053 f_r): inside the slip range,
    # but every line is a shaft harmonic.
    fr = 30.0
    x = impulse_train_record(
        rng, fs_hz=FS, duration_s=10.0, rate_hz=3 * fr, snr_db=-8.0, jitter=0.0
    )
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing("6203-2RS JEM SKF"),
        shaft_speed_hz=fr,
        model_matching=False,
    )
    assert d.verdict in ("healthy", "no_call")


def test_an_inner_race_faults_harmonics_do_not_make_the_outer_race_count(rng) -> None:
    """On a 6205, 2 x BPFI = 10.83 f_r lies within the slip range of 3 x BPFO: an
    inner-race fault's own lines make the outer comb significant through its 3rd and
    6th harmonics. That family must not count, nor show as evidence, and say why."""
    x = _fault_record(rng, BEARINGS[0], 1797.0, "inner", snr_db=-5.0)
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(BEARINGS[0]), shaft_speed_hz=1797.0 / 60.0,
        model_matching=False,
    )  # fmt: skip
    assert d.verdict == "inner"
    assert d.significance["outer"] > 3.0  # significant by its lines ...
    assert d.weak["outer"].startswith("significant only through lines of the inner fault's")
    assert {e.family for e in d.evidence} == {"inner"}  # ... which are the inner fault's
    assert any(n.startswith("outer: significant only through lines of the inner") for n in d.notes)


def test_two_faults_at_once_each_keep_their_own_lines(rng) -> None:
    """An outer- and an inner-race fault together: the outer comb shares two harmonics
    with the inner fault's series, but its others stand out on their own."""
    fr = 1797.0 / 60.0
    x = _fault_record(rng, BEARINGS[0], 1797.0, "inner", snr_db=-5.0) + _fault_record(
        rng, BEARINGS[0], 1797.0, "outer", snr_db=-5.0
    )
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(BEARINGS[0]), shaft_speed_hz=fr, model_matching=False
    )
    assert "outer" not in d.weak and "inner" not in d.weak
    assert {"outer", "inner"} <= {e.family for e in d.evidence}


def _knock(rng, n: int, peak: float) -> np.ndarray:
    """One knock: 20 ms of a 4.2 kHz ringing at ``peak``, somewhere mid-record."""
    t = np.arange(int(0.02 * FS)) / FS
    ring = peak * np.exp(-t / 0.004) * np.sin(2 * np.pi * 4200.0 * t)
    out = np.zeros(n)
    start = int(rng.integers(n // 4, 3 * n // 4))
    out[start : start + ring.size] = ring
    return out


@pytest.mark.parametrize("family", ["outer", "inner", None])
def test_one_knock_neither_hides_a_fault_nor_makes_one(rng, family: str | None) -> None:
    # A knock 100 times the record's RMS dominates every averaging segment it
    # touches; averaged in, it hid a -12 dB inner-race fault in 6 of 6 records.
    bearing = BEARINGS[0]
    if family is None:
        x = rng.standard_normal(int(FS * 10))
    else:
        x = _fault_record(rng, bearing, 1797.0, family, snr_db=-12.0)
    x = x / x.std() + _knock(rng, x.size, 100.0)
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing(bearing),
        shaft_speed_hz=1797.0 / 60.0,
        model_matching=False,
    )
    assert d.verdict == (family or "healthy")


def test_strong_inner_race_fault_on_a_6203_at_64_khz_is_called_inner() -> None:
    # A 6203 at 1500 rpm sampled at 64 kHz for 4 s (a common test-rig set-up), inner
    # race at 0 dB, nominal speed 3 % high. BPFI = 4.95 f_r sits near 5 f_r, so the
    # first harmonic's strongest peak lies next to a comb term: the robustness check
    # once removed that peak and with it the whole comb; it removes the comb's own
    # strongest term. With 1 Hz bins the fault's lines (0.6 Hz from the shaft
    # harmonics, 1.005 x BPFI) sit on the bins that the refined speed's shaft
    # harmonics claim in some records (the speed refinement takes the sideband
    # comb, 0.6 % low): those read as shaft lines, never as another fault.
    geometry = BearingGeometry(
        name="6203 test rig", n_balls=8, ball_diameter_m=6.75e-3, pitch_diameter_m=28.55e-3
    )
    fs, fr = 64_000.0, 25.0
    bpfi = fault_frequencies(geometry, shaft_speed_hz=fr).bpfi_hz
    verdicts = []
    for seed in range(12):
        rng = np.random.default_rng(seed)
        x = impulse_train_record(
            rng,
            fs_hz=fs,
            duration_s=4.0,
            rate_hz=bpfi * 1.005,
            snr_db=0.0,
            resonance_hz=3500.0,
            modulation_hz=fr,
            modulation_depth=0.8,
            jitter=0.01,
        )
        t = np.arange(x.size) / fs
        x = x + x.std() * sum(
            a * np.sin(2 * np.pi * h * fr * t + h) for h, a in ((1, 0.4), (2, 0.2), (3, 0.1))
        )
        d = diagnose(x, fs_hz=fs, geometry=geometry, shaft_speed_hz=fr * 1.03, model_matching=False)
        verdicts.append(d.verdict)
    assert verdicts.count("inner") >= 4
    assert set(verdicts) <= {"inner", "healthy", "no_call"}


@pytest.mark.xfail(
    strict=True,
    reason=(
        "known limit: impacts with almost no slip (0.05 % timing jitter) are discrete "
        "lines, which cepstral pre-whitening flattens with the machine's own lines; at "
        "-10 dB the record reads healthy (with 1 % jitter: outer)"
    ),
)
def test_strictly_periodic_outer_race_impacts_are_detected(rng) -> None:
    bearing = BEARINGS[0]
    fr = 1797.0 / 60.0
    x = impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=10.0,
        rate_hz=fault_orders_of(bearing)["outer"] * fr,
        snr_db=-10.0,
        jitter=0.0005,
    )
    x = x + 0.3 * x.std() * np.sin(2 * np.pi * fr * np.arange(x.size) / FS)
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing(bearing),
        shaft_speed_hz=1797.0 / 60.0,
        model_matching=False,
    )
    assert d.verdict == "outer"


@pytest.mark.parametrize("offset", [-0.10, -0.05, 0.05, 0.10])
def test_nominal_speed_up_to_ten_percent_off(rng, offset: float) -> None:
    bearing = "6205-2RS JEM SKF"
    rpm_true = 1730.0
    fr = rpm_true / 60.0
    x = _fault_record(rng, bearing, rpm_true, "inner")
    t = np.arange(x.size) / FS
    # Shaft lines (unbalance, misalignment) as on any running machine.
    for h, a in ((1, 0.4), (2, 0.2), (3, 0.1)):
        x = x + a * x.std() * np.sin(2 * np.pi * h * fr * t)
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing(bearing),
        shaft_speed_hz=fr * (1 + offset),
        model_matching=False,
    )
    assert d.speed_refined
    assert abs(d.shaft_speed_hz - fr) / fr < 0.005
    assert d.verdict == "inner"


def test_diagnosis_to_dict_is_json_safe(rng) -> None:
    x = _fault_record(rng, BEARINGS[0], 1800.0, "outer", snr_db=-10.0)
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing(BEARINGS[0]),
        shaft_speed_hz=1800.0 / 60.0,
        model_matching=False,
    )
    assert isinstance(d, Diagnosis)
    out = json.loads(json.dumps(d.to_dict(), allow_nan=False))
    for key in (
        "verdict",
        "confidence",
        "shaft_speed_hz",
        "band_hz",
        "fault_frequencies_hz",
        "evidence",
        "signature_match",
        "size_mm",
        "size_interval_mm",
        "algorithm_version",
    ):
        assert key in out
    assert out["algorithm_version"] == ALGORITHM_VERSION
    assert set(out["evidence"][0]) == {"family", "harmonic", "expected_hz", "found_hz", "snr_db"}
    assert 0.0 <= out["confidence"] <= 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fs_hz": 0.0}, "fs_hz must be > 0"),
        ({"fs_hz": "12000"}, "fs_hz must be a real number"),
        ({"shaft_speed_hz": -5.0}, "shaft_speed_hz must be > 0"),
        ({"shaft_speed_hz": True}, "shaft_speed_hz must be a real number"),
        ({"load_n": -1.0}, "load_n must be > 0"),
        ({"geometry": "6205"}, "geometry must be a BearingGeometry, got '6205'"),
        ({"model_matching": "yes"}, "model_matching"),
    ],
)
def test_diagnose_rejects_bad_arguments(kwargs: dict, match: str) -> None:
    args = {"fs_hz": FS, "geometry": get_bearing(BEARINGS[0]), "shaft_speed_hz": 30.0} | kwargs
    with pytest.raises(ParameterError, match=match):
        diagnose(np.ones(12_000), **args)


def test_diagnose_rejects_nan_samples() -> None:
    x = np.ones(12_000)
    x[5] = np.inf
    with pytest.raises(ParameterError, match="samples"):
        diagnose(x, fs_hz=FS, geometry=get_bearing(BEARINGS[0]), shaft_speed_hz=1800.0 / 60.0)


def test_family_strength_is_typed_from_significance_and_weakness() -> None:
    from model.diagnosis.classify import Strength, _strengths

    sig = {"outer": 5.0, "inner": 4.0, "ball": 0.5}
    weak = {"inner": "significant only through one line", "ball": "on a shaft harmonic"}
    strength = _strengths(sig, weak)
    assert strength == {"outer": Strength.COUNTS, "inner": Strength.WEAK, "ball": Strength.SILENT}
    assert [f for f, st in strength.items() if st.at_face_value] == ["outer"]
    assert _strengths({"outer": 0.1}, {}) == {"outer": Strength.ABSENT}
    assert Strength.ABSENT.at_face_value
