"""The engine's report of a diagnosis in one JSON column, ``result``.

The size interval, shaft speed, band, fault frequencies, evidence, signature scores and
``details`` were columns of their own that no query filters or sorts on: they move into
``result`` whole, beside copies of the verdict, confidence, size and algorithm version
(which stay columns). The downgrade splits ``result`` back into the old columns.

Revision ID: 0007_diagnosis_result
Revises: 0006_monitoring
Create Date: 2026-12-18
"""

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op

revision: str = "0007_diagnosis_result"
down_revision: str | None = "0006_monitoring"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# the columns that move into ``result`` (and out of it again on a downgrade)
_FLOATS = (
    "size_interval_low_mm",
    "size_interval_high_mm",
    "shaft_speed_hz",
    "band_low_hz",
    "band_high_hz",
)
_JSONS = ("fault_frequencies_hz", "evidence", "signature_match", "details")
# the columns the result repeats, for queries
_KEPT = ("verdict", "confidence", "size_mm", "algorithm_version")

_diagnoses = sa.table(
    "diagnoses",
    sa.column("id", sa.Uuid()),
    sa.column("result", sa.JSON()),
    *(sa.column(name, sa.Float()) for name in _FLOATS),
    *(sa.column(name, sa.JSON()) for name in _JSONS),
    *(sa.column(name) for name in _KEPT),
)


def _pair(low: float | None, high: float | None) -> list[float] | None:
    return [low, high] if low is not None and high is not None else None


def _result(row: Any) -> dict[str, Any]:
    return {
        **(row.details or {}),
        **{name: getattr(row, name) for name in _KEPT},
        "shaft_speed_hz": row.shaft_speed_hz,
        "band_hz": _pair(row.band_low_hz, row.band_high_hz),
        "size_interval_mm": _pair(row.size_interval_low_mm, row.size_interval_high_mm),
        "fault_frequencies_hz": row.fault_frequencies_hz,
        "evidence": row.evidence,
        "signature_match": row.signature_match,
    }


def _columns(result: dict[str, Any]) -> dict[str, Any]:
    band = result.get("band_hz") or [None, None]
    interval = result.get("size_interval_mm") or [None, None]
    moved = {*_KEPT, "shaft_speed_hz", "band_hz", "size_interval_mm"}
    return {
        "size_interval_low_mm": interval[0],
        "size_interval_high_mm": interval[1],
        "shaft_speed_hz": result.get("shaft_speed_hz"),
        "band_low_hz": band[0],
        "band_high_hz": band[1],
        "fault_frequencies_hz": result.get("fault_frequencies_hz", {}),
        "evidence": result.get("evidence", []),
        "signature_match": result.get("signature_match", {}),
        "details": {k: v for k, v in result.items() if k not in moved and k not in _JSONS},
    }


def upgrade() -> None:
    with op.batch_alter_table("diagnoses") as batch:
        batch.add_column(sa.Column("result", sa.JSON(), nullable=True))
    connection = op.get_bind()
    columns = [_diagnoses.c[name] for name in (*_FLOATS, *_JSONS, *_KEPT)]
    for row in connection.execute(sa.select(_diagnoses.c.id, *columns)).all():
        connection.execute(
            _diagnoses.update().where(_diagnoses.c.id == row.id).values(result=_result(row))
        )
    with op.batch_alter_table("diagnoses") as batch:
        batch.alter_column("result", existing_type=sa.JSON(), nullable=False)
        for name in (*_FLOATS, *_JSONS):
            batch.drop_column(name)


def downgrade() -> None:
    with op.batch_alter_table("diagnoses") as batch:
        for name in _FLOATS:
            batch.add_column(sa.Column(name, sa.Float(), nullable=True))
        for name in _JSONS:
            batch.add_column(sa.Column(name, sa.JSON(), nullable=True))
    connection = op.get_bind()
    for row in connection.execute(sa.select(_diagnoses.c.id, _diagnoses.c.result)).all():
        connection.execute(
            _diagnoses.update().where(_diagnoses.c.id == row.id).values(**_columns(row.result))
        )
    with op.batch_alter_table("diagnoses") as batch:
        for name in _JSONS:
            batch.alter_column(name, existing_type=sa.JSON(), nullable=False)
        batch.drop_column("result")
