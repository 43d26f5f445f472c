"""A float32 record is analysed as the float64 record of the same values: the diagnosis
(on upload and re-run), the envelope spectrum and the console's charts are the same."""

from __future__ import annotations

from typing import Any

import numpy as np

from tests.service.conftest import bearer, make_key
from tests.service.diagnosis_support import BEARING, FS_HZ, LOAD_N, RPM, _signal
from tests.ui.conftest import sign_in

# what differs between two diagnoses of two records
_OWN = {"id", "record_id", "created_at", "measured_at"}


def _post(client: Any, auth: dict[str, str], x: np.ndarray) -> dict[str, Any]:
    response = client.post(
        "/v1/records",
        params={
            "bearing": BEARING,
            "fs_hz": FS_HZ,
            "rpm": RPM,
            "load_n": LOAD_N,
            "units": "m/s^2",
            "dtype": x.dtype.name,
        },
        content=x.tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    assert body["diagnosis_status"] == "done" and body["dtype"] == x.dtype.name
    return body


def _without_own(diagnosis: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in diagnosis.items() if k not in _OWN}


def test_float32_record_is_diagnosed_drawn_and_re_run_as_its_float64_twin(app, client) -> None:
    key = make_key(app)
    auth = bearer(key)
    x32 = np.frombuffer(_signal("outer", 0), dtype="<f4")
    narrow = _post(client, auth, x32)
    wide = _post(client, auth, x32.astype("<f8"))
    assert narrow["diagnosis"]["verdict"] == "outer"
    assert _without_own(narrow["diagnosis"]) == _without_own(wide["diagnosis"])
    # a re-run reads the float32 blob whole (converted to float64) instead of in blocks
    rerun = client.post(f"/v1/records/{narrow['id']}/diagnoses", headers=auth)
    assert rerun.status_code == 201, rerun.text
    assert _without_own(rerun.json()) == _without_own(narrow["diagnosis"])

    def spectrum(record: dict[str, Any]) -> dict[str, Any]:
        response = client.get(f"/v1/records/{record['id']}/envelope-spectrum", headers=auth)
        assert response.status_code == 200, response.text
        return {k: v for k, v in response.json().items() if k not in {"record_id", "diagnosis_id"}}

    assert spectrum(narrow) == spectrum(wide)
    sign_in(client, key)

    def traces(record: dict[str, Any], **params: Any) -> dict[str, Any]:
        response = client.get(f"/ui/api/records/{record['id']}/traces", params=params)
        assert response.status_code == 200, response.text
        body: dict[str, Any] = response.json()
        return body

    charts = traces(narrow, columns=300)
    assert {"waveform", "spectrum", "envelope"} <= charts.keys() and charts["envelope"]
    assert charts == traces(wide, columns=300)
    zoom = {"kind": "waveform", "lo": 0.5, "hi": 0.52, "columns": 400}
    assert traces(narrow, **zoom) == traces(wide, **zoom)
    # the waveform's samples are the upload's
    drawn = np.array(traces(narrow, **zoom)["waveform"]["y_max"])
    first = round(0.5 * FS_HZ)
    np.testing.assert_allclose(drawn, x32[first : first + drawn.size], rtol=1e-5, atol=1e-6)
