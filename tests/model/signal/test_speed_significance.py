"""Shaft-speed refinement: a comb must stand out from the spectrum's own lines.

The rigid-rotor simulator has no unbalance, so its records hold no shaft-rate
line: the refinement must fall back to the flagged nominal speed instead of
latching onto harmonics of a fault comb or of the contact-resonance lines.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from model.bearing import Defect, SimulationCase, get_bearing, simulate_response
from model.diagnosis import diagnose
from model.signal.speed import refine_speed

FS = 12_000.0
RPM = 1797.0
FR = RPM / 60.0


@functools.lru_cache(maxsize=8)
def _simulated(bearing: str, race: str) -> np.ndarray:
    case = SimulationCase(shaft_speed_hz=FR, load_n=500.0, defect=Defect(race, 0.5e-3, 0.3e-3))
    res = simulate_response(get_bearing(bearing), case, duration_s=1.0, fs_hz=FS)
    return np.asarray(res.acceleration_x, dtype=float)


def _check_speed(d, fr: float) -> None:
    if d.speed_refined:
        assert abs(d.shaft_speed_hz - fr) / fr < 0.005
    else:
        assert d.shaft_speed_hz == pytest.approx(FR)
        assert any("nominal speed used" in n for n in d.notes)


@pytest.mark.parametrize(
    ("bearing", "race"),
    [
        ("6205-2RS JEM SKF", "outer"),
        ("6205-2RS JEM SKF", "inner"),
        ("6203-2RS JEM SKF", "outer"),
        pytest.param(
            "6203-2RS JEM SKF",
            "inner",
            marks=pytest.mark.xfail(
                strict=True,
                reason="known limit: in 1 s (1 Hz bins) the BPFI - m f_r sidebands "
                "(BPFI = 4.95 f_r) form a comb 1.6 % below f_r that the refinement takes",
            ),
        ),
    ],
)
def test_simulated_defect_one_second_12k(bearing: str, race: str) -> None:
    x = _simulated(bearing, race)
    d = diagnose(
        x, fs_hz=FS, geometry=get_bearing(bearing), shaft_speed_hz=RPM / 60.0, model_matching=False
    )
    assert d.verdict == race
    _check_speed(d, FR)


def test_simulated_6203_inner_verdict_despite_sideband_comb() -> None:
    # The speed limit above does not make a wrong verdict.
    x = _simulated("6203-2RS JEM SKF", "inner")
    d = diagnose(
        x,
        fs_hz=FS,
        geometry=get_bearing("6203-2RS JEM SKF"),
        shaft_speed_hz=RPM / 60.0,
        model_matching=False,
    )
    # 1 s: BPFI = 4.95 f_r lies within a bin of 5 f_r, so the record may not tell
    # them apart (no_call, saying so); never another family
    assert d.verdict in ("inner", "no_call")
    assert abs(d.shaft_speed_hz - FR) / FR < 0.02


def test_simulated_outer_has_no_shaft_line_so_nominal_is_used() -> None:
    # The regression: the 6205 outer-race record locked onto ~32.7 Hz (4 x an
    # 8.26 Hz line family), after which 5 x BPFO looked like 3 x BPFI.
    est = refine_speed(_simulated("6205-2RS JEM SKF", "outer"), fs_hz=FS, nominal_hz=FR)
    assert not est.refined
    assert est.shaft_speed_hz == FR


def test_harmonics_of_a_denser_comb_are_not_a_shaft_comb(rng: np.random.Generator) -> None:
    # A 1 s record with lines every 8.25 Hz (a third of the 1 Hz bins hold
    # one): 4 x 8.25 = 33 Hz is within 10 % of 30 Hz and its "harmonics" are
    # all strong lines, but no stronger than the family's lines between them.
    t = np.arange(int(FS * 1)) / FS
    x = rng.standard_normal(t.size)
    for k in range(1, 40):
        x += 0.3 * np.sin(2 * np.pi * 8.25 * k * t + k)
    est = refine_speed(x, fs_hz=FS, nominal_hz=30.0)
    assert not est.refined
    assert est.shaft_speed_hz == 30.0


def test_two_combs_in_range_the_one_nearest_nominal(rng: np.random.Generator) -> None:
    t = np.arange(int(FS * 10)) / FS
    x = rng.standard_normal(t.size)
    # The far comb is the (slightly) stronger one: by score alone it would win.
    for f, a in ((28.0, 0.33), (31.0, 0.3)):
        for h in range(1, 5):
            x += a / h * np.sin(2 * np.pi * h * f * t + h)
    est = refine_speed(x, fs_hz=FS, nominal_hz=30.5)
    assert est.refined
    assert abs(est.shaft_speed_hz - 31.0) < 0.05
