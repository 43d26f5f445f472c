"""The stored sample type of each record: float16, float32 or float64.

Every record stored before this revision has a float64 blob, which the server default
says. The column is added and dropped in place (``ALTER TABLE ... ADD/DROP COLUMN``, its
check a constraint of the column), without rebuilding ``records``. SQLite drops a
column from 3.35 on.

The downgrade leaves the blobs alone: a float32 blob is a valid ``.npy`` file that the
earlier code reads, diagnoses and serves as it is.

Revision ID: 0008_sample_dtype
Revises: 0007_diagnosis_result
Create Date: 2026-12-18
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0008_sample_dtype"
down_revision: str | None = "0007_diagnosis_result"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.execute(
        "ALTER TABLE records ADD COLUMN dtype VARCHAR(8) DEFAULT 'float64' NOT NULL "
        "CONSTRAINT ck_records_dtype CHECK (dtype IN ('float16', 'float32', 'float64'))"
    )


def downgrade() -> None:
    op.execute("ALTER TABLE records DROP COLUMN dtype")
