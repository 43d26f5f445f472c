"""Signature library: physics of the predicted patterns, caching, persistence, checks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from model.bearing import get_bearing, static_load_rating_n
from model.diagnosis.signatures import (
    DEFAULT_SIZES_MM,
    MIN_SHAFT_SPEED_HZ,
    N_HARMONICS,
    Signature,
    SignatureLibrary,
    build_signature_library,
    clear_signature_cache,
    default_loads_n,
    library_key,
    node_key,
    signature_cache_info,
    speed_node_hz,
)
from model.diagnosis.signatures import simulate as sigsim
from model.errors import ParameterError

BEARING = "6205-2RS JEM SKF"
SHAFT_HZ = 29.95


@pytest.fixture(scope="module")
def geometry():  # type: ignore[no-untyped-def]
    return get_bearing(BEARING)


@pytest.fixture(scope="module")
def library(geometry) -> SignatureLibrary:  # type: ignore[no-untyped-def]
    return build_signature_library(geometry, shaft_speed_hz=SHAFT_HZ)


class _DictStore:
    """A persistent store as the service would provide (here: a dict of JSON text)."""

    def __init__(self, as_bytes: bool = False) -> None:
        self.rows: dict[str, str] = {}
        self.as_bytes = as_bytes

    def get(self, key: str):  # type: ignore[no-untyped-def]
        text = self.rows.get(key)
        if text is None:
            return None
        return text.encode() if self.as_bytes else json.loads(text)

    def put(self, key: str, value: dict) -> None:  # type: ignore[type-arg]
        self.rows[key] = json.dumps(value)


@pytest.fixture
def counted(monkeypatch):  # type: ignore[no-untyped-def]
    """Count the batched simulator calls made while building libraries."""
    calls = {"n": 0}
    real = sigsim._simulate_cases

    def counting(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(sigsim, "_simulate_cases", counting)
    clear_signature_cache()
    yield calls
    clear_signature_cache()


def test_library_holds_every_hypothesis_size_and_default_load(library, geometry) -> None:
    assert library.hypotheses == ("outer", "inner", "ball")
    assert library.sizes_mm == DEFAULT_SIZES_MM
    assert library.loads_n == default_loads_n(geometry)
    assert len(library.signatures) == 3 * len(DEFAULT_SIZES_MM) * 3
    for sig in library.signatures:
        assert len(sig.harmonics) == len(sig.sidebands) == N_HARMONICS
        assert max(sig.harmonics) == pytest.approx(1.0)
        assert all(0.0 < v <= 1.0 for v in sig.harmonics)


def test_default_loads_span_light_to_moderate_fractions_of_c0(geometry) -> None:
    # ISO 76 with f0 = 13.5: 6205 (9 balls of 7.94 mm) -> 7.66 kN; SKF lists 7.8 kN.
    assert static_load_rating_n(geometry) == pytest.approx(7660.0, rel=0.01)
    loads = default_loads_n(geometry)
    assert loads[0] == pytest.approx(0.01 * 7660.0, rel=0.01)
    assert loads[-1] == pytest.approx(0.1 * 7660.0, rel=0.01)


def test_outer_race_pattern_is_unmodulated_and_inner_race_is_load_zone_modulated(
    library,
) -> None:
    # Outer: the defect is fixed relative to the load -> no +/- f_r sidebands (up to
    # 0.8 mm; longer defects unload the ball and the rigid rotor bounces irregularly).
    # Inner: the defect passes the load zone once a turn -> sidebands near the carrier.
    for sig in library.select("outer"):
        if sig.size_mm <= 0.8:
            assert np.max(20 * np.log10(sig.sideband_ratios())) < -20.0
    for sig in library.select("inner"):
        assert np.min(20 * np.log10(sig.sideband_ratios()[:3])) > -6.0


def test_ball_defect_is_modulated_at_the_cage_rate(library, geometry) -> None:
    from model.bearing import fault_orders

    orders = fault_orders(geometry)
    for sig in library.select("ball"):
        assert sig.fault_order == pytest.approx(2 * orders.bsf_hz)
        assert sig.modulation_order == pytest.approx(orders.ftf_hz)
        assert np.min(20 * np.log10(sig.sideband_ratios()[:3])) > -6.0


def test_harmonic_rolloff_steepens_as_entry_to_exit_time_grows(library) -> None:
    # A longer defect stretches the impact (L / v_rel) and lowers the high harmonics.
    for hyp in ("outer", "inner"):
        for load in library.loads_n:
            sigs = {s.size_mm: s for s in library.select(hyp, load_n=load)}
            short, long_ = sigs[0.1], sigs[0.8]
            assert long_.harmonics[-1] < short.harmonics[-1] * 10 ** (-1.0 / 20)
            assert short.harmonics[-1] > 10 ** (-1.0 / 20)


def test_pulse_duration_and_ball_drop_follow_the_geometry(library, geometry) -> None:
    r = geometry.ball_radius_m
    gamma = geometry.diameter_ratio
    omega_c = math.pi * library.shaft_speed_hz * (1 - gamma)
    v_outer = omega_c * geometry.outer_raceway_radius_m
    for sig in library.select("outer"):
        length = sig.size_mm * 1e-3
        assert sig.pulse_duration_s == pytest.approx(length / v_outer, rel=1e-9)
        assert sig.ball_drop_m == pytest.approx(
            min(0.3e-3, r - math.sqrt(r * r - length * length / 4)), rel=1e-9
        )


def test_cache_hit_returns_the_same_library_without_simulating(geometry, counted) -> None:
    first = build_signature_library(
        geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8)
    )
    assert counted["n"] == 1
    # Within the same 1 % speed bin and 10 % load bin: a hit.
    again = build_signature_library(
        geometry, shaft_speed_hz=30.05, load_n=201.0, sizes_mm=(0.2, 0.8)
    )
    assert again is first
    assert counted["n"] == 1
    info = signature_cache_info()
    assert info["hits"] == 1 and info["misses"] == 1 and info["simulations"] == 1


def test_another_speed_node_is_simulated_anew(geometry, counted) -> None:
    build_signature_library(geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8))
    build_signature_library(geometry, shaft_speed_hz=31.0, load_n=200.0, sizes_mm=(0.2, 0.8))
    assert counted["n"] == 2


def test_one_node_serves_every_speed_bin_near_it(geometry, counted) -> None:
    # 2^(39/8) = 29.34 Hz serves 28.2-30.5 Hz: CWRU's 1720-1797 rpm in one simulation.
    speeds = (28.4, 28.9, 29.34, 29.95, 30.4)
    views = [
        build_signature_library(geometry, shaft_speed_hz=f, load_n=200.0, sizes_mm=(0.2, 0.8))
        for f in speeds
    ]
    assert counted["n"] == 1
    assert len({v.key for v in views}) == 5
    # each at the centre of its 1 % bin (log bins: within 0.5 %)
    assert [v.shaft_speed_hz for v in views] == pytest.approx(speeds, rel=0.0051)
    # the orders and ratios are the node's; the entry-to-exit time follows the speed
    slow, fast = views[0].signatures[0], views[-1].signatures[0]
    assert slow.harmonics == fast.harmonics and slow.fault_order == fast.fault_order
    assert slow.pulse_duration_s * views[0].shaft_speed_hz == pytest.approx(
        fast.pulse_duration_s * views[-1].shaft_speed_hz, rel=1e-12
    )


def test_speed_nodes_are_eight_an_octave_and_bounded_below(geometry) -> None:
    assert speed_node_hz(29.95) == pytest.approx(2 ** (39 / 8))
    assert speed_node_hz(1.7) == MIN_SHAFT_SPEED_HZ == 2.0
    assert speed_node_hz(5000.0) == 1024.0
    with pytest.raises(ParameterError, match=r"shaft_speed_hz must be >= 1\.6 Hz"):
        build_signature_library(geometry, shaft_speed_hz=1.0)


def test_simulated_length_is_bounded_in_turns_whatever_the_speed() -> None:
    # What the probe found: a library at 1 rpm integrated 8 turns of 60 s at 20 kHz.
    # Now the slowest node is 2 Hz: every node is 8 turns of at most 10,000 samples.
    from model.diagnosis.signatures.simulate import _record_length

    steps = []
    for k in range(8, 81):
        f = 2 ** (k / 8)
        fs_hz, settle_s, duration_s = _record_length(f)
        assert duration_s * f == pytest.approx(8.0)
        assert settle_s * f == pytest.approx(2.0)
        n_sub = max(1, math.ceil((1 / fs_hz) / (math.radians(0.1) / (2 * math.pi * f)) - 1e-9))
        steps.append(round(duration_s * fs_hz) * n_sub)
    assert max(steps) <= 80_000
    assert max(steps) <= 3 * min(steps)


def test_library_signatures_match_direct_simulations_at_the_record_speed(geometry) -> None:
    """A record at 1797 rpm is served by the 29.34 Hz node, 2 % away."""
    speed, load, sizes = 29.95, 229.8, (0.1, 0.2, 0.8, 2.2)
    clear_signature_cache()
    view = build_signature_library(geometry, shaft_speed_hz=speed, load_n=load, sizes_mm=sizes)
    clear_signature_cache()
    served = {(s.hypothesis, s.size_mm): s for s in view.signatures}

    def direct(f: float) -> dict:  # type: ignore[type-arg]
        sigs = sigsim.simulate_signatures(geometry, f, (view.loads_n[0],), sizes)
        return {(s.hypothesis, s.size_mm): s for s in sigs}

    def worst_db(a: Signature, b: Signature, part: str) -> float:
        x, y = np.asarray(getattr(a, part)), np.asarray(getattr(b, part))
        return float(np.max(np.abs(20 * np.log10(x / y))))

    at_speed = direct(view.shaft_speed_hz)
    # Short defects keep their pattern in shaft orders: within 0.1 dB (the outer
    # race's leaked sidebands, 40 dB down, within 1 dB).
    for (hyp, size), sig in served.items():
        if size <= 0.2:
            assert worst_db(sig, at_speed[hyp, size], "harmonics") < 0.1
            assert worst_db(sig, at_speed[hyp, size], "sidebands") < (
                1.0 if hyp == "outer" else 0.1
            )
    # Long ones change by dB between speeds 1 % apart: the node is no further from the
    # direct simulation than a simulation 1 % away is.
    near = direct(view.shaft_speed_hz * 1.01)
    long_ = [k for k in served if k[1] >= 0.8]
    node_db = np.mean([worst_db(served[k], at_speed[k], "harmonics") for k in long_])
    near_db = np.mean([worst_db(near[k], at_speed[k], "harmonics") for k in long_])
    assert node_db <= near_db + 1.0


@pytest.mark.parametrize("as_bytes", [False, True])
def test_persistent_store_survives_a_cold_memory_cache(geometry, counted, as_bytes) -> None:
    store = _DictStore(as_bytes=as_bytes)
    built = build_signature_library(
        geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8), store=store
    )
    assert list(store.rows) == [
        node_key(geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8))
    ]
    clear_signature_cache()  # a restarted service
    loaded = build_signature_library(
        geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8), store=store
    )
    assert counted["n"] == 1
    assert loaded == built
    assert signature_cache_info()["store_hits"] == 1


def test_stale_store_entry_is_rebuilt(geometry, counted) -> None:
    store = _DictStore()
    key = node_key(geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8))
    store.rows[key] = json.dumps({"version": "sig-0", "key": key})
    build_signature_library(
        geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8), store=store
    )
    assert counted["n"] == 1


def test_serialisation_round_trip_is_exact(library) -> None:
    text = json.dumps(library.to_dict())
    back = SignatureLibrary.from_dict(json.loads(text))
    assert back == library
    one = library.signatures[5]
    assert Signature.from_dict(json.loads(json.dumps(one.to_dict()))) == one


def test_key_names_bearing_speed_and_load_bins(geometry) -> None:
    key = library_key(geometry, shaft_speed_hz=29.95, load_n=None)
    assert BEARING in key and "Wunknown" in key
    assert key == library_key(geometry, shaft_speed_hz=29.96, load_n=None)
    assert key != library_key(geometry, shaft_speed_hz=29.95, load_n=500.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"shaft_speed_hz": 0.0}, "shaft_speed_hz"),
        ({"shaft_speed_hz": -3.0}, "shaft_speed_hz"),
        ({"shaft_speed_hz": float("nan")}, "shaft_speed_hz"),
        ({"shaft_speed_hz": "30"}, "shaft_speed_hz"),
        ({"shaft_speed_hz": 30.0, "load_n": 0.0}, "load_n"),
        ({"shaft_speed_hz": 30.0, "sizes_mm": (0.8, 0.2)}, "sizes_mm"),
        ({"shaft_speed_hz": 30.0, "sizes_mm": (0.2,)}, "sizes_mm"),
        ({"shaft_speed_hz": 30.0, "sizes_mm": (0.0, 0.2)}, "sizes_mm"),
        ({"shaft_speed_hz": 30.0, "store": object()}, "store"),
    ],
)
def test_rejects_invalid_arguments(geometry, kwargs, match) -> None:
    with pytest.raises(ParameterError, match=match):
        build_signature_library(geometry, **kwargs)


def test_rejects_a_non_geometry() -> None:
    with pytest.raises(ParameterError, match="geometry"):
        build_signature_library("6205", shaft_speed_hz=30.0)


def test_from_dict_rejects_malformed_data() -> None:
    with pytest.raises(ParameterError, match="version"):
        SignatureLibrary.from_dict({"version": "other"})
    with pytest.raises(ParameterError, match="Signature"):
        Signature.from_dict({"hypothesis": "outer"})


def test_concurrent_requests_for_one_operating_point_simulate_once(geometry, counted) -> None:
    import threading

    out: list[SignatureLibrary] = []

    def build() -> None:
        out.append(
            build_signature_library(
                geometry, shaft_speed_hz=30.0, load_n=200.0, sizes_mm=(0.2, 0.8)
            )
        )

    threads = [threading.Thread(target=build) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert counted["n"] == 1
    assert all(lib is out[0] for lib in out)
