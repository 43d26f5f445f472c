"""Alarm rules: create and list them, move their states on each new diagnosis, list and
acknowledge the changes. Every change and every new fault diagnosis goes to the
organization's webhooks through the outbox, in the diagnosis' own transaction."""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any

from sqlalchemy.orm import Session

from service.alarms import repository
from service.alarms.repository import AlarmFilters
from service.alarms.rules import FAULTS, ZONES, metric_value, next_state
from service.alarms.schemas import AlarmPage, AlarmRead, AlarmRuleCreate, AlarmRuleRead
from service.assets.service import get_point
from service.errors import NotFound, Unprocessable
from service.orm.diagnoses import Diagnosis
from service.orm.monitoring import Alarm, AlarmRule
from service.paging import Position, decode_cursor, encode_cursor
from service.webhooks.outbox import enqueue_event

ALARM_CHANGED = "alarm.changed"
DIAGNOSIS_FAULT = "diagnosis.fault"


def _threshold(value: float | str | None) -> float | None:
    return ZONES[value] if isinstance(value, str) else value


def rule_read(rule: AlarmRule) -> AlarmRuleRead:
    return AlarmRuleRead.model_validate(rule, from_attributes=True)


def alarm_read(alarm: Alarm) -> AlarmRead:
    return AlarmRead.model_validate(alarm, from_attributes=True)


def create_rule(
    session: Session, org_id: uuid.UUID, point_id: uuid.UUID, payload: AlarmRuleCreate
) -> AlarmRuleRead:
    point = get_point(session, org_id, point_id)
    alert_at = _threshold(payload.alert_at)
    danger_at = _threshold(payload.danger_at)
    assert alert_at is not None
    if danger_at is not None and danger_at < alert_at:
        raise Unprocessable(f"danger_at ({danger_at:g}) must be >= alert_at ({alert_at:g})")
    rule = AlarmRule(
        organization_id=org_id,
        point_id=point.id,
        name=payload.name.strip(),
        metric=payload.metric,
        alert_at=alert_at,
        danger_at=danger_at,
        hysteresis=payload.hysteresis,
        state="normal",
    )
    session.add(rule)
    session.flush()
    return rule_read(rule)


def list_rules(session: Session, org_id: uuid.UUID, point_id: uuid.UUID) -> list[AlarmRuleRead]:
    get_point(session, org_id, point_id)
    return [rule_read(r) for r in repository.rules_of_point(session, org_id, point_id)]


def get_rule(session: Session, org_id: uuid.UUID, rule_id: uuid.UUID) -> AlarmRule:
    """The rule, or 404 (also for another organization's rule)."""
    rule = repository.get_rule(session, org_id, rule_id)
    if rule is None:
        raise NotFound(f"no alarm rule {rule_id}")
    return rule


def delete_rule(session: Session, org_id: uuid.UUID, rule_id: uuid.UUID) -> None:
    session.delete(get_rule(session, org_id, rule_id))
    session.flush()


def evaluate_rules(session: Session, row: Diagnosis) -> list[Alarm]:
    """Move the states of the rules of ``row``'s point; one alarm per state that changed."""
    if row.point_id is None:
        return []
    rules = repository.rules_of_point(session, row.organization_id, row.point_id, for_update=True)
    baseline = None
    if any(rule.metric == "size_growth_mm" for rule in rules):
        baseline = repository.first_size_mm(session, row.organization_id, row.point_id)
    changes = []
    for rule in rules:
        value = metric_value(rule.metric, row, baseline_size_mm=baseline)
        if value is None:
            continue
        state = next_state(
            rule.state,
            value,
            alert_at=rule.alert_at,
            danger_at=rule.danger_at,
            hysteresis=rule.hysteresis,
        )
        if state == rule.state:
            continue
        alarm = Alarm(
            organization_id=row.organization_id,
            rule_id=rule.id,
            point_id=row.point_id,
            diagnosis_id=row.id,
            record_id=row.record_id,
            state=state,
            previous_state=rule.state,
            metric=rule.metric,
            value=value,
            raised_at=datetime.now(UTC),
        )
        rule.state = state
        session.add(alarm)
        changes.append(alarm)
    session.flush()
    return changes


def on_new_diagnosis(session: Session, row: Diagnosis, payload: dict[str, Any]) -> None:
    """Alarms and webhook events of a diagnosis just stored (``payload``: its JSON)."""
    for alarm in evaluate_rules(session, row):
        enqueue_event(
            session, row.organization_id, ALARM_CHANGED, alarm_read(alarm).model_dump(mode="json")
        )
    if row.verdict in FAULTS:
        enqueue_event(session, row.organization_id, DIAGNOSIS_FAULT, payload)


def list_alarms(
    session: Session, org_id: uuid.UUID, filters: AlarmFilters, *, cursor: str | None, limit: int
) -> AlarmPage:
    """One page of alarms, newest change first."""
    after = decode_cursor(cursor) if cursor else None
    rows = repository.list_alarms(session, org_id, filters, after=after, limit=limit + 1)
    page, more = rows[:limit], len(rows) > limit
    next_cursor = encode_cursor(Position(page[-1].raised_at, page[-1].id)) if more else None
    return AlarmPage(items=[alarm_read(a) for a in page], next_cursor=next_cursor)


def acknowledge(
    session: Session, org_id: uuid.UUID, alarm_id: uuid.UUID, note: str | None
) -> AlarmRead:
    """Mark an alarm seen; a second acknowledgement keeps the first one's time and note."""
    alarm = repository.get_alarm(session, org_id, alarm_id)
    if alarm is None:
        raise NotFound(f"no alarm {alarm_id}")
    if alarm.acknowledged_at is None:
        alarm.acknowledged_at = datetime.now(UTC)
        alarm.acknowledged_note = note
        session.flush()
    return alarm_read(alarm)
