"""The durable diagnosis queue, and an admin role for API keys.

Every existing record gets its job: done when it has a diagnosis, else pending, so a
record left undiagnosed before this revision is diagnosed by the queue too.

Revision ID: 0004_queue_keys
Revises: 0003
Create Date: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004_queue_keys"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "diagnosis_jobs",
        sa.Column("record_id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("lease_expires_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("claimed_by", sa.String(length=200), nullable=True),
        sa.Column("last_error", sa.Text(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(
            "status IN ('pending', 'done', 'failed')", name=op.f("ck_diagnosis_jobs_status")
        ),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_diagnosis_jobs_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["record_id"],
            ["records.id"],
            name=op.f("fk_diagnosis_jobs_record_id_records"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("record_id", name=op.f("pk_diagnosis_jobs")),
    )
    op.create_index(
        "ix_diagnosis_jobs_status_lease",
        "diagnosis_jobs",
        ["status", "lease_expires_at"],
        unique=False,
    )
    op.execute(
        "INSERT INTO diagnosis_jobs (record_id, organization_id, status, attempts, "
        "created_at, updated_at) "
        "SELECT r.id, r.organization_id, "
        "CASE WHEN EXISTS (SELECT 1 FROM diagnoses d WHERE d.record_id = r.id) "
        "THEN 'done' ELSE 'pending' END, 0, r.created_at, r.created_at FROM records r"
    )
    with op.batch_alter_table("api_keys") as batch:
        batch.drop_constraint(op.f("ck_api_keys_role"), type_="check")
        batch.create_check_constraint(
            op.f("ck_api_keys_role"), sa.text("role IN ('read', 'write', 'admin')")
        )


def downgrade() -> None:
    # an admin key becomes a write key: it keeps what it could do but managing keys
    op.execute("UPDATE api_keys SET role = 'write' WHERE role = 'admin'")
    with op.batch_alter_table("api_keys") as batch:
        batch.drop_constraint(op.f("ck_api_keys_role"), type_="check")
        batch.create_check_constraint(
            op.f("ck_api_keys_role"), sa.text("role IN ('read', 'write')")
        )
    op.drop_index("ix_diagnosis_jobs_status_lease", table_name="diagnosis_jobs")
    op.drop_table("diagnosis_jobs")
