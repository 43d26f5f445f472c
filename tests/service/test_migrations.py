from __future__ import annotations

import uuid

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect
from sqlalchemy.exc import IntegrityError

import service.orm.tables  # noqa: F401
from service.db import alembic_config, downgrade, make_engine, migrate
from service.orm import Base


def test_migrations_up_down_up(database_url: str) -> None:
    engine = make_engine(database_url)
    try:
        downgrade(database_url, "base")
        remaining = set(inspect(engine).get_table_names()) - {"alembic_version"}
        assert remaining == set()
        migrate(database_url)
        tables = set(inspect(engine).get_table_names())
        assert {t.name for t in Base.metadata.sorted_tables} <= tables
    finally:
        migrate(database_url)
        engine.dispose()


def test_schema_matches_tables_alembic_check(database_url: str) -> None:
    # `alembic check`: no difference between the migrated schema and the ORM tables
    command.check(alembic_config(database_url))
    engine = make_engine(database_url)
    with engine.connect() as connection:
        diff = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    engine.dispose()
    assert diff == []


def test_0004_queues_the_records_stored_before_it(database_url: str) -> None:
    from datetime import UTC, datetime

    from sqlalchemy import text

    engine = make_engine(database_url)
    now = datetime.now(UTC).replace(tzinfo=None).isoformat(sep=" ")
    ids = {"diagnosed": uuid.uuid4(), "undiagnosed": uuid.uuid4()}
    org = uuid.uuid4()

    def key(value: uuid.UUID) -> str:  # Uuid columns: 32 hex digits on SQLite
        return value.hex if engine.dialect.name == "sqlite" else str(value)

    try:
        downgrade(database_url, "0003")
        with engine.begin() as connection:
            connection.execute(
                text("INSERT INTO organizations (id, name, created_at) VALUES (:id, 'm', :t)"),
                {"id": key(org), "t": now},
            )
            for record_id in ids.values():
                connection.execute(
                    text(
                        "INSERT INTO records (id, organization_id, bearing_name, fs_hz, rpm, "
                        "units, n_samples, source_format, measured_at, created_at, blob_key, "
                        "blob_sha256, blob_bytes) VALUES (:id, :org, 'b', 1, 1, 'g', 1, 'raw', "
                        ":t, :t, 'k', 's', 1)"
                    ),
                    {"id": key(record_id), "org": key(org), "t": now},
                )
            connection.execute(
                text(
                    "INSERT INTO diagnoses (id, record_id, organization_id, measured_at, "
                    "verdict, confidence, fault_frequencies_hz, evidence, signature_match, "
                    "details, algorithm_version, parameters, created_at) VALUES (:id, :r, "
                    ":org, :t, 'healthy', 1, '{}', '[]', '{}', '{}', 'v', '{}', :t)"
                ),
                {"id": key(uuid.uuid4()), "r": key(ids["diagnosed"]), "org": key(org), "t": now},
            )
        migrate(database_url)
        with engine.connect() as connection:
            jobs = dict(
                connection.execute(text("SELECT record_id, status FROM diagnosis_jobs")).all()
            )
        assert {str(k).replace("-", ""): v for k, v in jobs.items()} == {
            ids["diagnosed"].hex: "done",
            ids["undiagnosed"].hex: "pending",
        }
    finally:
        migrate(database_url)
        with engine.begin() as connection:
            connection.execute(text("DELETE FROM organizations"))
        engine.dispose()


# A diagnosis row as 0006 kept it: the engine's report spread over columns and details.
_OLD_COLUMNS = {
    "verdict": "outer",
    "confidence": 0.875,
    "size_mm": 0.42,
    "size_interval_low_mm": 0.25,
    "size_interval_high_mm": 0.61,
    "shaft_speed_hz": 29.93,
    "band_low_hz": 2100.0,
    "band_high_hz": 4300.0,
    "fault_frequencies_hz": {"ftf_hz": 11.9, "bpfo_hz": 107.3, "bpfi_hz": 162.1, "bsf_hz": None},
    "evidence": [
        {"family": "outer", "harmonic": 1, "expected_hz": 107.3, "found_hz": 107.5, "snr_db": 18.2}
    ],
    "signature_match": {"healthy": 0.05, "outer": 0.9, "inner": 0.05, "ball": None},
    "details": {
        "shaft_speed_uncertainty_hz": 0.02,
        "speed_refined": True,
        "significance": {"outer": 12.5, "inner": 0.3, "ball": None},
        "size_basis": "entry and exit",
        "notes": ["a note"],
        "quality": {"ok": True, "flags": ["spikes"], "message": "m", "details": {"spikes": 3.0}},
        "weak": {"inner": "one line"},
        "decoy_p": {"outer": 0.01},
        "size_resolution_mm": None,
        "size_below_resolution": False,
    },
    "algorithm_version": "bcm-diag-2.0.0",
    "parameters": {
        "load_n": None,
        "load_source": "unknown",
        "model_matching": True,
        "bearing": "6205-2RS JEM SKF",
        "rpm": 1797.0,
        "fs_hz": 12000.0,
        "n_samples": 1,
    },
}


def test_0007_moves_the_report_into_result_and_back(database_url: str) -> None:
    from datetime import UTC, datetime

    import sqlalchemy as sa

    from service.db import session_scope
    from service.diagnoses.service import read_diagnosis
    from service.orm.diagnoses import Diagnosis

    engine = make_engine(database_url)
    now = datetime(2026, 3, 1, 12, tzinfo=UTC)
    org, record, diagnosis = uuid.uuid4(), uuid.uuid4(), uuid.uuid4()
    # the tables as 0006 left them, typed so that each dialect gets its own JSON and UUIDs
    diagnoses = sa.table(
        "diagnoses",
        *(sa.column(n, sa.Uuid()) for n in ("id", "record_id", "organization_id")),
        *(sa.column(n, sa.DateTime(timezone=True)) for n in ("measured_at", "created_at")),
        *(
            sa.column(n, sa.JSON() if isinstance(v, dict | list) else None)
            for n, v in _OLD_COLUMNS.items()
        ),
    )
    try:
        downgrade(database_url, "0006_monitoring")
        with engine.begin() as connection:
            connection.execute(
                sa.text("INSERT INTO organizations (id, name, created_at) VALUES (:id, 'm', :t)"),
                {"id": org.hex if engine.dialect.name == "sqlite" else str(org), "t": now},
            )
            connection.execute(
                sa.text(
                    "INSERT INTO records (id, organization_id, bearing_name, fs_hz, rpm, "
                    "units, n_samples, source_format, measured_at, created_at, blob_key, "
                    "blob_sha256, blob_bytes) VALUES (:id, :org, 'b', 1, 1, 'g', 1, 'raw', "
                    ":t, :t, 'k', 's', 1)"
                ).bindparams(
                    sa.bindparam("id", type_=sa.Uuid()), sa.bindparam("org", type_=sa.Uuid())
                ),
                {"id": record, "org": org, "t": now},
            )
            connection.execute(
                diagnoses.insert().values(
                    id=diagnosis,
                    record_id=record,
                    organization_id=org,
                    measured_at=now,
                    created_at=now,
                    **_OLD_COLUMNS,
                )
            )
        migrate(database_url)
        columns = {c["name"] for c in inspect(engine).get_columns("diagnoses")}
        assert "result" in columns and not columns & {"band_low_hz", "evidence", "details"}
        with session_scope(engine) as session:
            read = read_diagnosis(session.get(Diagnosis, diagnosis)).model_dump(mode="json")
        details = _OLD_COLUMNS["details"]
        assert read == {
            **{k: v for k, v in details.items() if v is not None},
            "id": str(diagnosis),
            "record_id": str(record),
            "point_id": None,
            "asset_id": None,
            "measured_at": "2026-03-01T12:00:00Z",
            "created_at": "2026-03-01T12:00:00Z",
            **{
                k: _OLD_COLUMNS[k]
                for k in ("verdict", "confidence", "size_mm", "shaft_speed_hz", "evidence")
            },
            **{k: _OLD_COLUMNS[k] for k in ("algorithm_version", "parameters")},
            "fault_frequencies_hz": _OLD_COLUMNS["fault_frequencies_hz"],
            "signature_match": _OLD_COLUMNS["signature_match"],
            "size_interval_mm": [0.25, 0.61],
            "band_hz": [2100.0, 4300.0],
            "size_resolution_mm": None,
            "indicators": None,
        }

        downgrade(database_url, "0006_monitoring")
        with engine.connect() as connection:
            restored = connection.execute(
                sa.select(*(diagnoses.c[n] for n in _OLD_COLUMNS)).where(
                    diagnoses.c.id == diagnosis
                )
            ).one()
        assert restored._asdict() == _OLD_COLUMNS
    finally:
        migrate(database_url)
        with engine.begin() as connection:
            connection.execute(sa.text("DELETE FROM organizations"))
        engine.dispose()


def test_0008_says_float64_for_the_records_stored_before_it(app, client) -> None:
    import hashlib
    import io
    from datetime import UTC, datetime

    import numpy as np
    from sqlalchemy import text

    from service.storage import BlobStore
    from tests.service.conftest import bearer, make_key

    url = app.state.settings.database_url
    key = make_key(app)
    engine = app.state.engine
    record_id = uuid.uuid4()
    x = np.random.default_rng(5).standard_normal(12_000)
    blob = BlobStore(app.state.settings.blob_dir).write_samples(f"old/{record_id}.npy", x)
    now = datetime.now(UTC).replace(tzinfo=None).isoformat(sep=" ")

    def as_key(value: uuid.UUID) -> str:  # Uuid columns: 32 hex digits on SQLite
        return value.hex if engine.dialect.name == "sqlite" else str(value)

    try:
        downgrade(url, "0007_diagnosis_result")
        assert "dtype" not in {c["name"] for c in inspect(engine).get_columns("records")}
        with engine.begin() as connection:
            org = connection.execute(text("SELECT id FROM organizations")).scalar_one()
            connection.execute(
                text(
                    "INSERT INTO records (id, organization_id, bearing_name, fs_hz, rpm, "
                    "units, n_samples, source_format, measured_at, created_at, blob_key, "
                    "blob_sha256, blob_bytes) VALUES (:id, :org, '6205-2RS JEM SKF', 12000, "
                    "1797, 'g', :n, 'raw', :t, :t, :key, :sha, :bytes)"
                ),
                {
                    "id": as_key(record_id),
                    "org": org,
                    "n": x.size,
                    "t": now,
                    "key": blob.key,
                    "sha": blob.sha256,
                    "bytes": blob.n_bytes,
                },
            )
        migrate(url)
        record = client.get(f"/v1/records/{record_id}", headers=bearer(key))
        assert record.status_code == 200, record.text
        assert record.json()["dtype"] == "float64"
        samples = client.get(f"/v1/records/{record_id}/samples", headers=bearer(key))
        assert samples.status_code == 200
        assert hashlib.sha256(samples.content).hexdigest() == record.json()["samples_sha256"]
        y = np.load(io.BytesIO(samples.content))
        assert y.dtype == np.float64 and y.tobytes() == x.tobytes()
        # the check holds on the migrated table too
        with pytest.raises(IntegrityError), engine.begin() as connection:
            connection.execute(
                text("UPDATE records SET dtype = 'int16' WHERE id = :id"), {"id": as_key(record_id)}
            )
    finally:
        migrate(url)


def test_table_rebuilds_keep_the_rows_that_refer_to_them(app, client, auth) -> None:
    # On SQLite a batch migration rebuilds a table (copy, drop, rename); with foreign
    # keys on, the drop would null or delete the rows of other tables that refer to it:
    # an alarm's diagnosis, a record's diagnoses.
    from sqlalchemy import text

    from tests.service.monitoring_support import make_iso_point, post_velocity

    point_id = make_iso_point(client, auth)
    rule = client.post(
        f"/v1/points/{point_id}/alarm-rules",
        json={"name": "v", "metric": "rms_velocity_mm_s", "alert_at": 2.8, "danger_at": 4.5},
        headers=auth,
    )
    assert rule.status_code == 201, rule.text
    post_velocity(client, auth, point_id, 1.0, hour=0)
    post_velocity(client, auth, point_id, 5.0, hour=1)
    url = app.state.settings.database_url
    engine = app.state.engine

    def links() -> list[tuple[object, ...]]:
        with engine.connect() as connection:
            return [
                tuple(row)
                for row in connection.execute(
                    text(
                        "SELECT a.id, a.diagnosis_id, a.record_id, "
                        "(SELECT count(*) FROM diagnoses) FROM alarms a ORDER BY a.id"
                    )
                )
            ]

    before = links()
    assert len(before) == 1 and before[0][1] is not None and before[0][3] == 2
    try:
        downgrade(url, "0006_monitoring")
        assert links() == before
        migrate(url)
        assert links() == before
    finally:
        migrate(url)
