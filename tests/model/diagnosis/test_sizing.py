"""Defect size from the entry-to-exit delay on simulated defects, and its resolution bound."""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest
from sig_records import BAND_HZ, housing

from model.bearing import fault_frequencies, get_bearing
from model.bearing.simulate import Defect, SimulationCase, simulate_batch
from model.diagnosis.sizing import SizeEstimate, estimate_size
from model.errors import ParameterError
from model.signal._filterbank import record_spectrum

FS_HZ = 51_200.0
SIZES_MM = (0.5, 1.0, 2.0, 4.0, 8.0)
BEARINGS = ("6205-2RS JEM SKF", "6203-2RS JEM SKF")
RPMS = (900.0, 1800.0)
SNRS_DB = (10.0, 0.0, -10.0)
RACES = ("outer", "inner")


def _fault_hz(geometry, race: str, shaft_hz: float) -> float:  # type: ignore[no-untyped-def]
    ff = fault_frequencies(geometry, shaft_speed_hz=shaft_hz)
    return ff.bpfo_hz if race == "outer" else ff.bpfi_hz


@lru_cache(maxsize=1)
def _grid() -> tuple[tuple[str, str, float, float, float, SizeEstimate], ...]:
    """(bearing, race, rpm, size_mm, snr_db, estimate) over the whole grid, one seed."""
    rng = np.random.default_rng(14)
    out = []
    for bearing in BEARINGS:
        geometry = get_bearing(bearing)
        for race in RACES:
            for rpm in RPMS:
                cases = [
                    SimulationCase(
                        shaft_speed_hz=rpm / 60.0,
                        load_n=200.0,
                        defect=Defect(race=race, length_m=s * 1e-3, depth_m=0.3e-3),  # type: ignore[arg-type]
                    )
                    for s in SIZES_MM
                    if s * 1e-3 / _race_radius(geometry, race) < 2 * math.pi / geometry.n_balls
                ]
                results = simulate_batch(
                    geometry, cases, duration_s=1.5, fs_hz=FS_HZ, transient_s=0.05
                )
                for case, r in zip(cases, results, strict=True):
                    x = housing(r.acceleration_x - r.acceleration_x.mean(), FS_HZ)
                    for snr in SNRS_DB:
                        noise = rng.standard_normal(x.size) * math.sqrt(
                            np.mean(x**2) / 10 ** (snr / 10)
                        )
                        est = estimate_size(
                            record_spectrum(x + noise, FS_HZ),
                            hypothesis=race,
                            band_hz=BAND_HZ,
                            fault_hz=_fault_hz(geometry, race, rpm / 60.0),
                            geometry=geometry,
                            shaft_speed_hz=rpm / 60.0,
                        )
                        size = case.defect.length_m * 1e3  # type: ignore[union-attr]
                        out.append((bearing, race, rpm, size, snr, est))
    return tuple(out)


def _race_radius(geometry, race: str) -> float:  # type: ignore[no-untyped-def]
    return geometry.outer_raceway_radius_m if race == "outer" else geometry.inner_raceway_radius_m


def _covered(size: float, est: SizeEstimate) -> bool:
    return est.interval_mm is not None and est.interval_mm[0] <= size <= est.interval_mm[1]


@pytest.mark.slow
def test_simulated_defects_lie_within_their_interval_on_80_percent() -> None:
    grid = _grid()
    assert len(grid) >= 100
    # Most of the grid is below resolution: one onset, which short defects show and
    # long ones too (their entry does not ring the band), so the bound must reach the
    # longest delay searched; only defects beyond it (8 mm at 1800 rpm) may fall out.
    assert np.mean([_covered(size, est) for *_, size, _, est in grid]) >= 0.8


@pytest.mark.slow
def test_a_long_defect_whose_entry_does_not_show_is_not_bounded_below_it() -> None:
    single = [
        (size, est)
        for *_, size, _, est in _grid()
        if est.below_resolution and "1 significant onsets" in est.basis and size >= 4.0
    ]
    assert single, "the grid has long defects seen by their exit alone"
    for size, est in single:
        assert est.interval_mm is not None and est.resolution_mm is not None
        # the bound is the longest delay searched, not the resolution X
        assert est.interval_mm[1] > est.resolution_mm
        assert "longest delay searched" in est.basis
        if size <= 4.0:  # a 4 mm delay fits in 0.4 fault periods on both bearings
            assert est.interval_mm[1] >= size, est.basis


@pytest.mark.slow
def test_no_point_estimate_below_what_the_record_resolves() -> None:
    for *_, est in _grid():
        if est.size_mm is not None:
            assert est.resolution_mm is not None and est.size_mm >= est.resolution_mm, est
            assert not est.below_resolution
        elif est.below_resolution:
            # X, or the longest length a repeated pair below resolution allows
            assert est.interval_mm is not None and est.resolution_mm is not None
            assert est.interval_mm[0] == 0.0 and est.interval_mm[1] >= est.resolution_mm
            assert est.basis.startswith("below resolution: smaller than")


@pytest.mark.slow
def test_resolved_sizes_are_close_to_the_simulated_ones() -> None:
    pairs = [(size, est.size_mm) for *_, size, _, est in _grid() if est.size_mm]
    assert len(pairs) >= 2
    assert all(abs(est - size) <= 0.25 * size for size, est in pairs), pairs


def test_a_slowly_sampled_record_reports_a_0p3_mm_defect_below_resolution() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    fs, shaft_hz = 5_000.0, 30.0
    case = SimulationCase(
        shaft_speed_hz=shaft_hz, load_n=200.0, defect=Defect("outer", 0.3e-3, 0.3e-3)
    )
    r = simulate_batch(geometry, [case], duration_s=2.0, fs_hz=fs, transient_s=0.05)[0]
    x = housing(r.acceleration_x - r.acceleration_x.mean(), fs)
    est = estimate_size(
        record_spectrum(x, fs),
        hypothesis="outer",
        band_hz=(1000.0, 2400.0),
        fault_hz=_fault_hz(geometry, "outer", shaft_hz),
        geometry=geometry,
        shaft_speed_hz=shaft_hz,
    )
    assert est.size_mm is None and est.below_resolution
    assert est.resolution_mm is not None and est.resolution_mm > 0.3
    assert est.interval_mm is not None and est.interval_mm[0] == 0.0
    assert est.interval_mm[1] >= est.resolution_mm
    assert "below resolution: smaller than" in est.basis
    json.dumps(est.to_dict())


def test_a_too_short_record_is_not_sized() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    x = np.random.default_rng(1).standard_normal(int(0.2 * FS_HZ))
    est = estimate_size(
        record_spectrum(x, FS_HZ),
        hypothesis="outer",
        band_hz=BAND_HZ,
        fault_hz=_fault_hz(geometry, "outer", 30.0),
        geometry=geometry,
        shaft_speed_hz=30.0,
    )
    assert est.size_mm is None and est.interval_mm is None and not est.below_resolution
    assert est.basis.startswith("size not measured")


def test_rejects_invalid_arguments() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    spec = record_spectrum(np.zeros(int(FS_HZ)), FS_HZ)
    good = dict(
        hypothesis="outer", band_hz=BAND_HZ, fault_hz=100.0, geometry=geometry, shaft_speed_hz=30.0
    )
    for name, value in (
        ("hypothesis", "cage"),
        ("shaft_speed_hz", 0.0),
        ("speed_uncertainty_hz", -1.0),
        ("fault_hz", float("nan")),
        ("band_hz", (5000.0, 1000.0)),
    ):
        with pytest.raises(ParameterError, match=name):
            estimate_size(spec, **{**good, name: value})  # type: ignore[arg-type]


def test_a_repeated_pair_below_resolution_bounds_the_size_by_its_own_delay() -> None:
    from tests.model.signal.bcm_synthetic import entry_exit_record

    geometry = get_bearing("6205-2RS JEM SKF")
    fs, rate_hz, band = 51_200.0, 36.0, (4000.0, 8000.0)  # resolution 4 / B = 1 ms
    shaft_hz = rate_hz / (fault_frequencies(geometry, shaft_speed_hz=1.0).bpfo_hz)
    x = entry_exit_record(
        np.random.default_rng(15), fs_hz=fs, duration_s=2.0, rate_hz=rate_hz, delay_s=1.5e-3,
        snr_db=0.0,
    )  # fmt: skip
    est = estimate_size(
        record_spectrum(x, fs),
        hypothesis="outer",
        band_hz=band,
        fault_hz=rate_hz,
        geometry=geometry,
        shaft_speed_hz=shaft_hz,
    )
    # v dt lies below 2 v dt_min: no point estimate, but the bound must hold the
    # longest defect that delay allows, 2 v dt, above the record's own resolution
    assert est.size_mm is None and est.below_resolution, est.basis
    assert est.interval_mm is not None and est.resolution_mm is not None
    assert est.interval_mm[0] == 0.0
    assert est.interval_mm[1] > est.resolution_mm
    assert est.interval_mm[1] >= 2.0 * est.contact_speed_m_s * 1.5e-3 * 1e3
    assert "the repeated pair" in est.basis
