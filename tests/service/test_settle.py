"""One rule for fs and speed given beside the file's, in the API, the CLI and evaluate."""

from __future__ import annotations

import io

import numpy as np
import pytest

from model.bearing import get_bearing
from service.settle import RTOL, Names, SettleError, settle

GEOMETRY = get_bearing("6205-2RS JEM SKF")
NAMES = Names(fs_hz="fs_hz", rpm="rpm")


def _settle(**given):  # type: ignore[no-untyped-def]
    values = {"fs_hz": None, "rpm": None, "file_fs_hz": None, "file_rpm": None, **given}
    return settle(**values, geometry=GEOMETRY, source="npz file", names=NAMES)


def test_file_values_fill_in_and_the_point_load_is_the_default() -> None:
    settled = settle(
        fs_hz=None,
        rpm=None,
        file_fs_hz=12000.0,
        file_rpm=1797.0,
        geometry=GEOMETRY,
        default_load_n=1500.0,
        source="npz file",
        names=NAMES,
    )
    assert (settled.fs_hz, settled.rpm, settled.load_n, settled.notes) == (
        12000.0, 1797.0, 1500.0, (),
    )  # fmt: skip
    assert settled.shaft_speed_hz == pytest.approx(1797.0 / 60.0)
    assert settled.geometry is GEOMETRY


def test_fs_within_rounding_of_the_file_is_accepted_beyond_it_refused() -> None:
    assert _settle(fs_hz=12000.0 * (1 + RTOL / 2), file_fs_hz=12000.0, rpm=1797.0).fs_hz > 12000
    with pytest.raises(SettleError, match=r"fs_hz=12000\.1 contradicts .* npz file \(12000 Hz\)"):
        _settle(fs_hz=12000.1, file_fs_hz=12000.0, rpm=1797.0)


def test_a_given_speed_wins_over_the_files_and_says_so() -> None:
    settled = _settle(fs_hz=12000.0, rpm=1797.0, file_rpm=1772.0)
    assert settled.rpm == 1797.0
    assert settled.notes == ("rpm=1797 overrides the speed in the npz file (1772 rpm)",)
    assert _settle(fs_hz=12000.0, rpm=1797.0, file_rpm=1797.0).notes == ()


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ({"rpm": 1797.0}, r"fs_hz is required: the npz file does not give the sampling rate"),
        ({"fs_hz": 12000.0}, r"rpm is required: the npz file does not give the shaft speed"),
    ],
)
def test_a_missing_value_is_named(given, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SettleError, match=message):
        _settle(**given)


def test_api_refuses_an_fs_contradicting_the_file_and_takes_its_rpm(client, auth) -> None:
    x = np.random.default_rng(0).standard_normal(24000)
    buffer = io.BytesIO()
    np.savez(buffer, signal=x, fs=12000.0, rpm=1750.0)
    headers = {**auth, "Content-Type": "application/x-npz"}
    params = {"bearing": "6205", "rpm": 1797}
    refused = client.post(
        "/v1/records", params={**params, "fs_hz": 12001}, content=buffer.getvalue(), headers=headers
    )
    assert refused.status_code == 422
    assert (
        "fs_hz=12001 contradicts the sampling rate in the npz file (12000 Hz)"
        in (refused.json()["detail"])
    )
    stored = client.post("/v1/records", params=params, content=buffer.getvalue(), headers=headers)
    assert stored.status_code == 201, stored.text
    assert (stored.json()["fs_hz"], stored.json()["rpm"]) == (12000.0, 1797.0)
