"""Request and response bodies of alarm rules and alarms."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

State = Literal["normal", "alert", "danger"]
Metric = Literal[
    "rms_m_s2",
    "peak_m_s2",
    "crest_factor",
    "kurtosis",
    "rms_velocity_mm_s",
    "envelope_rms_m_s2",
    "iso20816_zone",
    "fault_confidence",
    "size_growth_mm",
]
Threshold = Annotated[float, Field(allow_inf_nan=False)] | Literal["A", "B", "C", "D"]


class AlarmRuleCreate(BaseModel):
    """A new rule on a measurement point."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1, max_length=200, description="What the rule is for.")
    metric: Metric = Field(
        description="What is compared: a level (an indicator name), iso20816_zone, "
        "fault_confidence (the confidence of an outer/inner/ball verdict, 0 when healthy) "
        "or size_growth_mm (size_mm minus the point's first estimated size)."
    )
    alert_at: Threshold = Field(
        description="Alert when the metric reaches this value (a zone letter for "
        "iso20816_zone, e.g. C)."
    )
    danger_at: Threshold | None = Field(
        default=None, description="Danger when the metric reaches this value (optional)."
    )
    hysteresis: float = Field(
        default=0.0,
        ge=0,
        allow_inf_nan=False,
        description="A state falls back only once the metric is this much below its "
        "threshold (metric units).",
    )

    @model_validator(mode="after")
    def _thresholds(self) -> AlarmRuleCreate:
        zone = self.metric == "iso20816_zone"
        for name in ("alert_at", "danger_at"):
            value = getattr(self, name)
            if value is not None and isinstance(value, str) != zone:
                raise ValueError(
                    f"{name}: give a zone letter A-D for iso20816_zone and a number otherwise"
                    f", got {value!r} for {self.metric}"
                )
        return self


class AlarmRuleRead(BaseModel):
    """An alarm rule and where it stands."""

    id: uuid.UUID = Field(description="Rule id.")
    point_id: uuid.UUID = Field(description="The point it watches.")
    name: str = Field(description="What the rule is for.")
    metric: Metric = Field(description="What is compared.")
    alert_at: float = Field(description="Alert threshold (zones as 1-4 for A-D).")
    danger_at: float | None = Field(description="Danger threshold (zones as 1-4 for A-D).")
    hysteresis: float = Field(description="Dead band below a threshold before a state falls.")
    state: State = Field(description="The rule's state now.")
    created_at: datetime = Field(description="When the rule was created (UTC).")


class AlarmRuleList(BaseModel):
    """Rules of a point."""

    items: list[AlarmRuleRead] = Field(description="The rules, oldest first.")


class AlarmRead(BaseModel):
    """One change of an alarm rule's state."""

    id: uuid.UUID = Field(description="Alarm id.")
    rule_id: uuid.UUID = Field(description="The rule whose state changed.")
    point_id: uuid.UUID = Field(description="Its measurement point.")
    diagnosis_id: uuid.UUID | None = Field(description="The diagnosis that changed it.")
    record_id: uuid.UUID | None = Field(description="The record of that diagnosis.")
    state: State = Field(description="The new state.")
    previous_state: State = Field(description="The state before.")
    metric: Metric = Field(description="What was compared.")
    value: float = Field(description="The metric's value that changed the state.")
    raised_at: datetime = Field(description="When the change happened (UTC).")
    acknowledged_at: datetime | None = Field(description="When someone acknowledged it.")
    acknowledged_note: str | None = Field(description="What they wrote.")


class AlarmPage(BaseModel):
    """One page of alarms, newest first."""

    items: list[AlarmRead] = Field(description="The alarms of this page.")
    next_cursor: str | None = Field(description="Pass as cursor for the next page.")


class AcknowledgeRequest(BaseModel):
    """An acknowledgement."""

    model_config = ConfigDict(extra="forbid")

    note: str | None = Field(default=None, max_length=2000, description="Free text.")
