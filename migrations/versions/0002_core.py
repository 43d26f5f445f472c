"""Core tables: organizations and API keys, bearings, assets and points, records.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "organizations",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_organizations")),
        sa.UniqueConstraint("name", name=op.f("uq_organizations_name")),
    )
    op.create_table(
        "api_keys",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("prefix", sa.String(length=32), nullable=False),
        sa.Column("key_sha256", sa.String(length=64), nullable=False),
        sa.Column("role", sa.String(length=8), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("revoked_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint("role IN ('read', 'write')", name=op.f("ck_api_keys_role")),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_api_keys_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_api_keys")),
        sa.UniqueConstraint("prefix", name=op.f("uq_api_keys_prefix")),
    )
    op.create_index(
        op.f("ix_api_keys_organization_id"), "api_keys", ["organization_id"], unique=False
    )
    op.create_table(
        "assets",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("description", sa.Text(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_assets_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_assets")),
        sa.UniqueConstraint("organization_id", "name", name="uq_assets_organization_id_name"),
    )
    op.create_index(op.f("ix_assets_organization_id"), "assets", ["organization_id"], unique=False)
    op.create_table(
        "bearings",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("n_balls", sa.Integer(), nullable=False),
        sa.Column("ball_diameter_mm", sa.Float(), nullable=False),
        sa.Column("pitch_diameter_mm", sa.Float(), nullable=False),
        sa.Column("contact_angle_deg", sa.Float(), nullable=False),
        sa.Column("source", sa.Text(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("ball_diameter_mm > 0", name=op.f("ck_bearings_ball_diameter_mm")),
        sa.CheckConstraint("n_balls >= 3", name=op.f("ck_bearings_n_balls")),
        sa.CheckConstraint(
            "pitch_diameter_mm > ball_diameter_mm", name=op.f("ck_bearings_pitch_diameter_mm")
        ),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_bearings_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_bearings")),
        sa.UniqueConstraint("organization_id", "name", name="uq_bearings_organization_id_name"),
    )
    op.create_index(
        op.f("ix_bearings_organization_id"), "bearings", ["organization_id"], unique=False
    )
    op.create_table(
        "points",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("asset_id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("bearing_name", sa.String(length=200), nullable=False),
        sa.Column("bearing_id", sa.Uuid(), nullable=True),
        sa.Column("direction", sa.String(length=16), nullable=False),
        sa.Column("load_n", sa.Float(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["asset_id"], ["assets.id"], name=op.f("fk_points_asset_id_assets"), ondelete="CASCADE"
        ),
        sa.ForeignKeyConstraint(
            ["bearing_id"],
            ["bearings.id"],
            name=op.f("fk_points_bearing_id_bearings"),
            ondelete="RESTRICT",
        ),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_points_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_points")),
        sa.UniqueConstraint("asset_id", "name", name="uq_points_asset_id_name"),
    )
    op.create_index(op.f("ix_points_asset_id"), "points", ["asset_id"], unique=False)
    op.create_index(op.f("ix_points_bearing_id"), "points", ["bearing_id"], unique=False)
    op.create_index(op.f("ix_points_organization_id"), "points", ["organization_id"], unique=False)
    op.create_table(
        "records",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("point_id", sa.Uuid(), nullable=True),
        sa.Column("asset_id", sa.Uuid(), nullable=True),
        sa.Column("bearing_name", sa.String(length=200), nullable=False),
        sa.Column("bearing_id", sa.Uuid(), nullable=True),
        sa.Column("fs_hz", sa.Float(), nullable=False),
        sa.Column("rpm", sa.Float(), nullable=False),
        sa.Column("load_n", sa.Float(), nullable=True),
        sa.Column("units", sa.String(length=8), nullable=False),
        sa.Column("n_samples", sa.Integer(), nullable=False),
        sa.Column("source_format", sa.String(length=16), nullable=False),
        sa.Column("measured_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("blob_key", sa.String(length=300), nullable=False),
        sa.Column("blob_sha256", sa.String(length=64), nullable=False),
        sa.Column("blob_bytes", sa.BigInteger(), nullable=False),
        sa.Column("idempotency_key", sa.String(length=255), nullable=True),
        sa.Column("request_sha256", sa.String(length=64), nullable=True),
        sa.CheckConstraint("fs_hz > 0", name=op.f("ck_records_fs_hz")),
        sa.CheckConstraint("n_samples > 0", name=op.f("ck_records_n_samples")),
        sa.CheckConstraint("rpm > 0", name=op.f("ck_records_rpm")),
        sa.ForeignKeyConstraint(
            ["asset_id"],
            ["assets.id"],
            name=op.f("fk_records_asset_id_assets"),
            ondelete="RESTRICT",
        ),
        sa.ForeignKeyConstraint(
            ["bearing_id"],
            ["bearings.id"],
            name=op.f("fk_records_bearing_id_bearings"),
            ondelete="RESTRICT",
        ),
        sa.ForeignKeyConstraint(
            ["organization_id"],
            ["organizations.id"],
            name=op.f("fk_records_organization_id_organizations"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["point_id"],
            ["points.id"],
            name=op.f("fk_records_point_id_points"),
            ondelete="RESTRICT",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_records")),
        sa.UniqueConstraint(
            "organization_id", "idempotency_key", name="uq_records_organization_id_idempotency_key"
        ),
    )
    op.create_index(op.f("ix_records_asset_id"), "records", ["asset_id"], unique=False)
    op.create_index(op.f("ix_records_bearing_id"), "records", ["bearing_id"], unique=False)
    op.create_index(
        "ix_records_org_measured_at_id",
        "records",
        ["organization_id", "measured_at", "id"],
        unique=False,
    )
    op.create_index(op.f("ix_records_point_id"), "records", ["point_id"], unique=False)


def downgrade() -> None:
    op.drop_index(op.f("ix_records_point_id"), table_name="records")
    op.drop_index("ix_records_org_measured_at_id", table_name="records")
    op.drop_index(op.f("ix_records_bearing_id"), table_name="records")
    op.drop_index(op.f("ix_records_asset_id"), table_name="records")
    op.drop_table("records")
    op.drop_index(op.f("ix_points_organization_id"), table_name="points")
    op.drop_index(op.f("ix_points_bearing_id"), table_name="points")
    op.drop_index(op.f("ix_points_asset_id"), table_name="points")
    op.drop_table("points")
    op.drop_index(op.f("ix_bearings_organization_id"), table_name="bearings")
    op.drop_table("bearings")
    op.drop_index(op.f("ix_assets_organization_id"), table_name="assets")
    op.drop_table("assets")
    op.drop_index(op.f("ix_api_keys_organization_id"), table_name="api_keys")
    op.drop_table("api_keys")
    op.drop_table("organizations")
