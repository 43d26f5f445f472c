"""Envelope spectra of stored records: JSON arrays with marked fault lines, PNG plots."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.service.conftest import bearer, make_key
from tests.service.diagnosis_support import FS_HZ, post_record

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _empty(app) -> None:  # type: ignore[no-untyped-def]
    from tests.conftest import _empty_tables

    _empty_tables(app.state.engine)
    app.state.engine.dispose()


def _spectrum(client, auth, record_id, **params):  # type: ignore[no-untyped-def]
    response = client.get(f"/v1/records/{record_id}/envelope-spectrum", params=params, headers=auth)
    assert response.status_code == 200, response.text
    return response.json()


def test_outer_record_spectrum_peaks_at_the_bpfo_marker(client, auth) -> None:
    record = post_record(client, auth, "outer")
    diagnosis = record["diagnosis"]
    body = _spectrum(client, auth, record["id"])
    freq, amp = np.array(body["frequency_hz"]), np.array(body["amplitude"])
    assert freq.size == amp.size > 10
    assert np.all(np.diff(freq) > 0)
    assert body["band_hz"] == pytest.approx(diagnosis["band_hz"], rel=1e-3)
    assert body["diagnosis_id"] == diagnosis["id"]
    assert body["fault_frequencies_hz"] == pytest.approx(diagnosis["fault_frequencies_hz"])
    bpfo = diagnosis["fault_frequencies_hz"]["bpfo_hz"]
    markers = {(m["family"], m["harmonic"]): m for m in body["markers"]}
    assert {("bpfo", 1), ("bpfi", 1), ("bsf", 1), ("ftf", 1)} <= set(markers)
    assert markers[("bpfo", 2)]["frequency_hz"] == pytest.approx(2 * bpfo)
    # by default the axis reaches past the fifth harmonic of the highest fault line
    assert freq[-1] <= body["max_hz"]
    assert body["max_hz"] >= 5 * diagnosis["fault_frequencies_hz"]["bpfi_hz"]
    # the strongest line of the spectrum sits at BPFO (synthetic record: no slip)
    low = freq > 0.5 * bpfo
    assert freq[low][np.argmax(amp[low])] == pytest.approx(bpfo, abs=3 * body["resolution_hz"])
    assert markers[("bpfo", 1)]["amplitude"] > 10 * np.median(amp)


def test_max_hz_bounds_the_axis(client, auth) -> None:
    record = post_record(client, auth, "outer")
    body = _spectrum(client, auth, record["id"], max_hz=200.0)
    assert body["max_hz"] == 200.0
    assert max(body["frequency_hz"]) <= 200.0
    assert all(m["frequency_hz"] <= 200.0 for m in body["markers"])
    assert (
        client.get(
            f"/v1/records/{record['id']}/envelope-spectrum", params={"max_hz": 0}, headers=auth
        ).status_code
        == 422
    )


def test_long_axes_are_decimated_keeping_the_peaks(settings) -> None:
    from service.main import create_app

    small = create_app(settings.model_copy(update={"max_spectrum_points": 64}))
    with TestClient(small) as client:
        headers = bearer(make_key(small))
        record = post_record(client, headers, "outer")
        full = client.get(
            f"/v1/records/{record['id']}/envelope-spectrum",
            params={"max_hz": 2000.0},
            headers=headers,
        ).json()
    _empty(small)
    assert len(full["frequency_hz"]) <= 64
    assert full["decimation"] > 1
    bpfo = record["diagnosis"]["fault_frequencies_hz"]["bpfo_hz"]
    freq, amp = np.array(full["frequency_hz"]), np.array(full["amplitude"])
    # the largest bin of each block is kept, so the BPFO line is still the peak
    low = freq > 0.5 * bpfo
    top = freq[low][np.argmax(amp[low])]
    assert top == pytest.approx(bpfo, abs=2 * full["decimation"] * full["resolution_hz"])


def test_band_can_be_given_and_is_checked(client, auth) -> None:
    record = post_record(client, auth, "outer")
    body = _spectrum(client, auth, record["id"], band_low_hz=2000.0, band_high_hz=4000.0)
    assert body["band_hz"][0] == pytest.approx(2000.0, abs=5.0)
    assert body["band_hz"][1] == pytest.approx(4000.0, abs=5.0)
    url = f"/v1/records/{record['id']}/envelope-spectrum"
    for params in (
        {"band_low_hz": 2000.0},
        {"band_low_hz": 4000.0, "band_high_hz": 2000.0},
        {"band_low_hz": 1000.0, "band_high_hz": FS_HZ},
    ):
        response = client.get(url, params=params, headers=auth)
        assert response.status_code == 422, params
        assert response.headers["content-type"].startswith("application/problem+json")


def test_png_is_a_valid_png(client, auth) -> None:
    record = post_record(client, auth, "outer")
    response = client.get(f"/v1/records/{record['id']}/envelope-spectrum.png", headers=auth)
    assert response.status_code == 200
    assert response.headers["content-type"] == "image/png"
    data = response.content
    assert data.startswith(PNG_SIGNATURE)
    length, kind = struct.unpack(">I4s", data[8:16])
    assert (length, kind) == (13, b"IHDR")
    width, height = struct.unpack(">II", data[16:24])
    assert (width, height) == (1000, 450)
    assert data.endswith(b"IEND\xaeB`\x82")


def test_another_organizations_record_is_404(client, auth, other_auth) -> None:
    record = post_record(client, auth, "outer")
    for path in ("envelope-spectrum", "envelope-spectrum.png"):
        response = client.get(f"/v1/records/{record['id']}/{path}", headers=other_auth)
        assert response.status_code == 404
        assert response.headers["content-type"].startswith("application/problem+json")
