"""Diagnoses of records and the persisted simulator signature libraries.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "signature_libraries",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("key", sa.String(length=512), nullable=False),
        sa.Column("signature_version", sa.String(length=32), nullable=False),
        sa.Column("algorithm_version", sa.String(length=64), nullable=False),
        sa.Column("payload", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_signature_libraries")),
        sa.UniqueConstraint("key", name=op.f("uq_signature_libraries_key")),
    )
    op.create_table(
        "diagnoses",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("record_id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("point_id", sa.Uuid(), nullable=True),
        sa.Column("asset_id", sa.Uuid(), nullable=True),
        sa.Column("measured_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("verdict", sa.String(length=16), nullable=False),
        sa.Column("confidence", sa.Float(), nullable=False),
        sa.Column("size_mm", sa.Float(), nullable=True),
        sa.Column("size_interval_low_mm", sa.Float(), nullable=True),
        sa.Column("size_interval_high_mm", sa.Float(), nullable=True),
        sa.Column("shaft_speed_hz", sa.Float(), nullable=True),
        sa.Column("band_low_hz", sa.Float(), nullable=True),
        sa.Column("band_high_hz", sa.Float(), nullable=True),
        sa.Column("fault_frequencies_hz", sa.JSON(), nullable=False),
        sa.Column("evidence", sa.JSON(), nullable=False),
        sa.Column("signature_match", sa.JSON(), nullable=False),
        sa.Column("details", sa.JSON(), nullable=False),
        sa.Column("algorithm_version", sa.String(length=64), nullable=False),
        sa.Column("parameters", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(
            "confidence >= 0 AND confidence <= 1", name=op.f("ck_diagnoses_confidence")
        ),
        sa.ForeignKeyConstraint(
            ["asset_id"],
            ["assets.id"],
            name=op.f("fk_diagnoses_asset_id_assets"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_diagnoses_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["point_id"],
            ["points.id"],
            name=op.f("fk_diagnoses_point_id_points"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["record_id"],
            ["records.id"],
            name=op.f("fk_diagnoses_record_id_records"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_diagnoses")),
    )
    op.create_index(op.f("ix_diagnoses_asset_id"), "diagnoses", ["asset_id"], unique=False)
    op.create_index(
        "ix_diagnoses_org_measured_at_id",
        "diagnoses",
        ["organization_id", "measured_at", "id"],
        unique=False,
    )
    op.create_index(
        "ix_diagnoses_point_measured_at", "diagnoses", ["point_id", "measured_at"], unique=False
    )
    op.create_index(
        "ix_diagnoses_record_created_at", "diagnoses", ["record_id", "created_at"], unique=False
    )


def downgrade() -> None:
    op.drop_index("ix_diagnoses_record_created_at", table_name="diagnoses")
    op.drop_index("ix_diagnoses_point_measured_at", table_name="diagnoses")
    op.drop_index("ix_diagnoses_org_measured_at_id", table_name="diagnoses")
    op.drop_index(op.f("ix_diagnoses_asset_id"), table_name="diagnoses")
    op.drop_table("diagnoses")
    op.drop_table("signature_libraries")
