"""/docs without a CDN, and the hint for a shaft speed typed in the wrong unit."""

from __future__ import annotations

import numpy as np

from tests.service.diagnosis_support import BEARING, FS_HZ


def test_docs_page_and_its_assets_come_from_the_app(client) -> None:
    page = client.get("/docs")
    assert page.status_code == 200
    html = page.text
    assert "cdn." not in html and "https://" not in html.split("<body>")[0]
    for asset in ("swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png"):
        assert f"/docs-assets/{asset}" in html
        response = client.get(f"/docs-assets/{asset}")
        assert response.status_code == 200, asset
        assert len(response.content) > 500
    assert "SwaggerUIBundle" in client.get("/docs-assets/swagger-ui-bundle.js").text


def test_rpm_typed_in_hz_below_the_minimum_gets_a_hint(client, auth) -> None:
    x = np.random.default_rng(3).standard_normal(round(FS_HZ * 4.0))
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 30},
        content=np.asarray(x, dtype="<f4").tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 422
    assert "30 rev/s is 1800 rev/min" in response.json()["detail"]


def test_rpm_typed_in_hz_gets_a_note(client, app, settings, auth) -> None:
    # 150 typed for 150 rev/s (9000 rev/min): accepted, but no shaft line is near
    # 2.5 Hz; stored only, then diagnosed without signature matching
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})
    rng = np.random.default_rng(3)
    t = np.arange(round(FS_HZ * 4.0)) / FS_HZ
    x = sum(np.sin(2 * np.pi * h * 149.75 * t + h) / h for h in range(1, 5))
    x = x + 0.5 * rng.standard_normal(t.size)
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 150},
        content=np.asarray(x, dtype="<f4").tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    diagnosis = client.post(
        f"/v1/records/{response.json()['id']}/diagnoses",
        json={"model_matching": False},
        headers=auth,
    )
    assert diagnosis.status_code == 201, diagnosis.text
    notes = diagnosis.json()["notes"]
    assert any("wrong unit" in note and "at 898" in note for note in notes), notes
