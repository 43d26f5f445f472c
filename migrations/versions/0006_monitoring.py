"""Monitoring: levels on diagnoses, ISO class of points, alarms, webhooks and their outbox.

Revision ID: 0006_monitoring
Revises: 0005_ui_sessions
Create Date: 2026-12-18
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006_monitoring"
down_revision: str | None = "0005_ui_sessions"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_LEVELS = (
    "rms_m_s2",
    "peak_m_s2",
    "crest_factor",
    "kurtosis",
    "rms_velocity_mm_s",
    "envelope_rms_m_s2",
)


def _fk(table: str, column: str, target: str, ondelete: str) -> sa.ForeignKeyConstraint:
    return sa.ForeignKeyConstraint(
        [column],
        [f"{target}.id"],
        name=op.f(f"fk_{table}_{column}_{target}"),
        ondelete=ondelete,
    )


def upgrade() -> None:
    with op.batch_alter_table("diagnoses") as batch:
        for name in _LEVELS:
            batch.add_column(sa.Column(name, sa.Float(), nullable=True))
        batch.add_column(sa.Column("iso20816_zone", sa.String(length=1), nullable=True))
    with op.batch_alter_table("points") as batch:
        batch.add_column(sa.Column("machine_group", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("support", sa.String(length=16), nullable=True))

    op.create_table(
        "alarm_rules",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("point_id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("metric", sa.String(length=32), nullable=False),
        sa.Column("alert_at", sa.Float(), nullable=False),
        sa.Column("danger_at", sa.Float(), nullable=True),
        sa.Column("hysteresis", sa.Float(), nullable=False),
        sa.Column("state", sa.String(length=8), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(
            "danger_at IS NULL OR danger_at >= alert_at", name=op.f("ck_alarm_rules_danger_at")
        ),
        sa.CheckConstraint("hysteresis >= 0", name=op.f("ck_alarm_rules_hysteresis")),
        sa.CheckConstraint(
            "state IN ('normal', 'alert', 'danger')", name=op.f("ck_alarm_rules_state")
        ),
        _fk("alarm_rules", "organization_id", "organizations", "CASCADE"),
        _fk("alarm_rules", "point_id", "points", "CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_alarm_rules")),
    )
    op.create_index(op.f("ix_alarm_rules_organization_id"), "alarm_rules", ["organization_id"])
    op.create_index(op.f("ix_alarm_rules_point_id"), "alarm_rules", ["point_id"])

    op.create_table(
        "alarms",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("rule_id", sa.Uuid(), nullable=False),
        sa.Column("point_id", sa.Uuid(), nullable=False),
        sa.Column("diagnosis_id", sa.Uuid(), nullable=True),
        sa.Column("record_id", sa.Uuid(), nullable=True),
        sa.Column("state", sa.String(length=8), nullable=False),
        sa.Column("previous_state", sa.String(length=8), nullable=False),
        sa.Column("metric", sa.String(length=32), nullable=False),
        sa.Column("value", sa.Float(), nullable=False),
        sa.Column("raised_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("acknowledged_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("acknowledged_note", sa.Text(), nullable=True),
        sa.CheckConstraint("state IN ('normal', 'alert', 'danger')", name=op.f("ck_alarms_state")),
        _fk("alarms", "diagnosis_id", "diagnoses", "SET NULL"),
        _fk("alarms", "organization_id", "organizations", "CASCADE"),
        _fk("alarms", "point_id", "points", "CASCADE"),
        _fk("alarms", "record_id", "records", "SET NULL"),
        _fk("alarms", "rule_id", "alarm_rules", "CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_alarms")),
    )
    op.create_index("ix_alarms_org_raised_at_id", "alarms", ["organization_id", "raised_at", "id"])
    op.create_index(op.f("ix_alarms_point_id"), "alarms", ["point_id"])
    op.create_index(op.f("ix_alarms_rule_id"), "alarms", ["rule_id"])

    op.create_table(
        "webhook_endpoints",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("url", sa.String(length=2000), nullable=False),
        sa.Column("secret", sa.String(length=128), nullable=False),
        sa.Column("description", sa.Text(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        _fk("webhook_endpoints", "organization_id", "organizations", "CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_webhook_endpoints")),
    )
    op.create_index(
        op.f("ix_webhook_endpoints_organization_id"), "webhook_endpoints", ["organization_id"]
    )

    op.create_table(
        "webhook_deliveries",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("organization_id", sa.Uuid(), nullable=False),
        sa.Column("endpoint_id", sa.Uuid(), nullable=False),
        sa.Column("event_id", sa.Uuid(), nullable=False),
        sa.Column("event_type", sa.String(length=64), nullable=False),
        sa.Column("payload", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("next_attempt_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("delivered_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("last_status", sa.Integer(), nullable=True),
        sa.Column("last_error", sa.Text(), nullable=True),
        _fk("webhook_deliveries", "endpoint_id", "webhook_endpoints", "CASCADE"),
        _fk("webhook_deliveries", "organization_id", "organizations", "CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_webhook_deliveries")),
    )
    op.create_index(
        "ix_webhook_deliveries_due", "webhook_deliveries", ["delivered_at", "next_attempt_at"]
    )
    op.create_index(
        op.f("ix_webhook_deliveries_endpoint_id"), "webhook_deliveries", ["endpoint_id"]
    )
    op.create_index(
        op.f("ix_webhook_deliveries_organization_id"), "webhook_deliveries", ["organization_id"]
    )


def downgrade() -> None:
    op.drop_table("webhook_deliveries")
    op.drop_table("webhook_endpoints")
    op.drop_table("alarms")
    op.drop_table("alarm_rules")
    with op.batch_alter_table("points") as batch:
        batch.drop_column("support")
        batch.drop_column("machine_group")
    with op.batch_alter_table("diagnoses") as batch:
        batch.drop_column("iso20816_zone")
        for name in reversed(_LEVELS):
            batch.drop_column(name)
