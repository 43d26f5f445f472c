"""Time to serve the console's record page for a 60 s, 48 kHz record.

Run ``python benchmarks/bench_console.py``. The record (2.88 million samples) is stored
through the API on a temporary SQLite database, with a diagnosis row giving its band, and
the page's data is requested as the browser does on opening it: the record with its
cursors (``/ui/api/records/{id}``) and the three charts reduced to 1,200 pixel columns
(``/ui/api/records/{id}/traces``), the spectra cache emptied first, so every FFT is
computed. Target: <= 0.3 s (median of several runs). Printed against a baseline of the
same run: the download of the raw samples (``GET /v1/records/{id}/samples``, the float32
``.npy`` a client would otherwise fetch and reduce itself), and ``np.load`` of the blob.
A zoom (a second range of the spectrum, cache warm) is timed too. It prints one
PASS/FAIL line and always exits 0.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

FS_HZ = 48_000.0
DURATION_S = 60.0
RPM = 1772.0
BEARING = "6205-2RS JEM SKF"
TARGET_S = 0.3
N_RUNS = 7
COLUMNS = 1200


def _median_s(call, runs: int = N_RUNS) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Median wall time and median process CPU time of ``call``, s."""
    wall, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        call()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def main() -> None:
    from fastapi.testclient import TestClient

    from model.bearing import fault_frequencies, get_bearing
    from service.auth.service import create_key
    from service.config import Settings
    from service.db import migrate, session_scope
    from service.main import create_app
    from service.orm.diagnoses import Diagnosis
    from service.orm.records import Record
    from service.storage import BlobStore

    tmp = Path(tempfile.mkdtemp(prefix="bcm-bench-console-"))
    url = f"sqlite:///{tmp / 'bench.db'}"
    migrate(url)
    settings = Settings(
        database_url=url, data_dir=tmp / "data", diagnosis_workers=0, diagnose_on_ingest=False
    )
    app = create_app(settings)
    with session_scope(app.state.engine) as session:
        key = create_key(session, organization="bench").token
    rng = np.random.default_rng(3)
    samples = rng.standard_normal(int(FS_HZ * DURATION_S)).astype("<f4")
    auth = {"Authorization": f"Bearer {key}"}
    with TestClient(app) as client:
        posted = client.post(
            "/v1/records",
            params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
            content=samples.tobytes(),
            headers={**auth, "Content-Type": "application/octet-stream"},
        )
        assert posted.status_code == 201, posted.text
        record_id = posted.json()["id"]
        ff = fault_frequencies(get_bearing(BEARING), shaft_speed_hz=RPM / 60.0)
        with session_scope(app.state.engine) as session:
            record = session.get(Record, uuid.UUID(record_id))
            assert record is not None
            session.add(
                Diagnosis(
                    record_id=record.id,
                    organization_id=record.organization_id,
                    measured_at=record.measured_at,
                    verdict="healthy",
                    confidence=0.9,
                    result={
                        "verdict": "healthy",
                        "confidence": 0.9,
                        "shaft_speed_hz": RPM / 60.0,
                        "band_hz": [2000.0, 6000.0],
                        "fault_frequencies_hz": {
                            "ftf_hz": ff.ftf_hz,
                            "bpfo_hz": ff.bpfo_hz,
                            "bpfi_hz": ff.bpfi_hz,
                            "bsf_hz": ff.bsf_hz,
                        },
                        "evidence": [],
                        "signature_match": {},
                        "speed_refined": True,
                        "algorithm_version": "bench",
                    },
                    algorithm_version="bench",
                    parameters={
                        "load_n": None,
                        "load_source": "unknown",
                        "model_matching": False,
                        "bearing": BEARING,
                        "rpm": RPM,
                        "fs_hz": FS_HZ,
                        "n_samples": samples.size,
                    },
                )
            )
            blob = BlobStore(settings.blob_dir).path(record.blob_key)
        signed_in = client.post("/ui/login", data={"api_key": key}, follow_redirects=False)
        assert signed_in.status_code == 303, signed_in.text

        sizes: dict[str, int] = {}

        def open_page() -> None:
            app.state.ui_spectra.clear()
            detail = client.get(f"/ui/api/records/{record_id}")
            traces = client.get(f"/ui/api/records/{record_id}/traces?columns={COLUMNS}")
            assert detail.status_code == traces.status_code == 200, traces.text
            sizes["page"] = len(detail.content) + len(traces.content)

        def zoom() -> None:
            r = client.get(
                f"/ui/api/records/{record_id}/traces?kind=spectrum&lo=50&hi=1500&columns={COLUMNS}"
            )
            assert r.status_code == 200, r.text

        def download() -> None:
            r = client.get(f"/v1/records/{record_id}/samples", headers=auth)
            assert r.status_code == 200
            sizes["samples"] = len(r.content)

        open_page()  # imports and first-call costs out of the figures
        load_s = _median_s(lambda: np.load(blob))
        download_s = _median_s(download)
        page_s = _median_s(open_page)
        zoom_s = _median_s(zoom)
    print(
        f"record: {DURATION_S:g} s at {FS_HZ:g} Hz ({samples.size} samples); "
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs"
    )
    rows = [
        ("baseline np.load of the blob", load_s),
        (f"baseline GET samples ({sizes['samples'] / 1e6:.1f} MB)", download_s),
        (f"record page data, cold ({sizes['page'] / 1e3:.0f} kB)", page_s),
        ("zoom of the spectrum, cache warm", zoom_s),
    ]
    for label, (wall, cpu) in rows:
        print(f"{label:42s} {1e3 * wall:7.1f} ms wall {1e3 * cpu:7.1f} ms CPU")
    print(
        f"record page data / samples download: {page_s[0] / download_s[0]:.2f} (wall), "
        f"{page_s[1] / download_s[1]:.2f} (CPU)"
    )
    verdict = "PASS" if page_s[0] <= TARGET_S else "FAIL"
    print(f"{verdict}: record page data {1e3 * page_s[0]:.0f} ms <= {1e3 * TARGET_S:.0f} ms (wall)")


if __name__ == "__main__":
    main()
