"""The one set of argument checks of model/: strict numbers, named errors."""

from __future__ import annotations

import numpy as np
import pytest

from model import _validate as check
from model.bearing import fault_frequencies, get_bearing
from model.errors import ParameterError
from model.signal import amplitude_spectrum, fast_kurtogram, squared_envelope_spectrum


@pytest.mark.parametrize("value", ["12000", True, False, None, [1.0], np.bool_(True)])
def test_positive_refuses_what_is_not_a_real_number(value: object) -> None:
    with pytest.raises(ParameterError, match=r"fs_hz must be a real number, got"):
        check.positive("fs_hz", value)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (0.0, r"fs_hz must be > 0, got 0.0"),
        (-1, r"fs_hz must be > 0, got -1"),
        (float("nan"), r"fs_hz must be finite, got nan"),
        (float("inf"), r"fs_hz must be finite, got inf"),
    ],
)
def test_positive_refuses_zero_negative_and_non_finite(value: float, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        check.positive("fs_hz", value)


@pytest.mark.parametrize("value", [12000, 12000.0, np.float32(12000.0), np.int64(12000)])
def test_positive_returns_a_float(value: object) -> None:
    out = check.positive("fs_hz", value)
    assert out == 12000.0
    assert type(out) is float


def test_non_negative_and_in_range_name_the_bound() -> None:
    assert check.non_negative("u", 0) == 0.0
    with pytest.raises(ParameterError, match=r"u must be >= 0, got -0.5"):
        check.non_negative("u", -0.5)
    assert check.in_range("tol", 0.2, 0.0, 0.2, low_open=True, high_open=False) == 0.2
    with pytest.raises(ParameterError, match=r"tol must be in \(0.0, 0.2\], got 0.0"):
        check.in_range("tol", 0.0, 0.0, 0.2, low_open=True, high_open=False)
    with pytest.raises(ParameterError, match=r"tol must be a real number, got '0.1'"):
        check.in_range("tol", "0.1", 0.0, 0.2, low_open=True, high_open=False)


@pytest.mark.parametrize("value", [True, 2.0, "3", np.float64(3.0)])
def test_integer_refuses_bools_floats_and_strings(value: object) -> None:
    with pytest.raises(ParameterError, match=r"n must be an integer, got"):
        check.integer("n", value, minimum=1)


def test_integer_checks_its_minimum() -> None:
    assert check.integer("n", np.int32(3), minimum=1) == 3
    with pytest.raises(ParameterError, match=r"n must be >= 1, got 0"):
        check.integer("n", 0, minimum=1)


def test_signal_1d_names_shape_length_and_finiteness() -> None:
    with pytest.raises(ParameterError, match=r"x must be 1-D, got shape \(2, 8\)"):
        check.signal_1d("x", np.zeros((2, 8)))
    with pytest.raises(ParameterError, match=r"x must hold at least 16 samples, got 3"):
        check.signal_1d("x", np.zeros(3))
    with pytest.raises(ParameterError, match=r"x must be finite"):
        check.signal_1d("x", [0.0] * 15 + [np.nan])
    with pytest.raises(ParameterError, match=r"x must be an array of numbers"):
        check.signal_1d("x", ["a"] * 16)


@pytest.mark.parametrize("dtype", ["<f2", "<f4", ">f4", "<f8", "<i2"])
def test_real_1d_keeps_a_real_array_as_it_is(dtype: str) -> None:
    x = np.arange(32).astype(dtype)
    assert check.real_1d("x", x) is x
    float16 = np.zeros(32, dtype="<f2")
    float16[-1] = np.inf
    with pytest.raises(ParameterError, match=r"x must be finite"):
        check.real_1d("x", float16)
    with pytest.raises(ParameterError, match=r"x must be 1-D, got shape \(2, 16\)"):
        check.real_1d("x", x.reshape(2, 16))
    with pytest.raises(ParameterError, match=r"x must hold at least 64 samples, got 32"):
        check.real_1d("x", x, min_length=64)
    # anything else is converted as signal_1d converts it
    assert check.real_1d("x", [1.0] * 16).dtype == np.float64


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (100.0, r"band_hz must be a pair \(lo, hi\) in Hz"),
        ((1.0, 2.0, 3.0), r"band_hz must be a pair \(lo, hi\) in Hz"),
        (("100", 200.0), r"band_hz\[0\] must be a real number, got '100'"),
        ((200.0, 100.0), r"band_hz must satisfy 0 <= lo < hi <= fs_hz/2 = 500"),
        ((100.0, 600.0), r"band_hz must satisfy 0 <= lo < hi <= fs_hz/2 = 500"),
    ],
)
def test_band_refuses_malformed_and_out_of_range_pairs(value: object, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        check.band("band_hz", value, fs_hz=1000.0)


def test_choice_and_instance_name_what_is_allowed() -> None:
    assert check.choice("race", "outer", ("outer", "inner")) == "outer"
    with pytest.raises(ParameterError, match=r"race must be one of \['inner', 'outer'\]"):
        check.choice("race", "cage", ("outer", "inner"))
    with pytest.raises(ParameterError, match=r"case must be a int or float, got 'x'"):
        check.instance("case", "x", (int, float))


# The same rule holds at every public entry point of model/: the bearing side and
# the signal side used to disagree ("12000" and True were accepted by the latter).
@pytest.mark.parametrize("fs_hz", ["12000", True])
def test_signal_functions_refuse_a_string_or_bool_rate(fs_hz: object) -> None:
    x = np.random.default_rng(0).standard_normal(4096)
    with pytest.raises(ParameterError, match="fs_hz must be a real number"):
        amplitude_spectrum(x, fs_hz=fs_hz)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="fs_hz must be a real number"):
        fast_kurtogram(x, fs_hz=fs_hz)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="fs_hz must be a real number"):
        squared_envelope_spectrum(x, fs_hz=fs_hz, band_hz=(100.0, 1000.0))  # type: ignore[arg-type]


@pytest.mark.parametrize("speed", ["30", True])
def test_bearing_functions_refuse_a_string_or_bool_speed(speed: object) -> None:
    with pytest.raises(ParameterError, match="shaft_speed_hz must be a real number"):
        fault_frequencies(get_bearing("6205"), shaft_speed_hz=speed)  # type: ignore[arg-type]
