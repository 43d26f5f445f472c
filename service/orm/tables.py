"""Every table of bearing-cm. Importing this module registers them on ``Base.metadata``."""

from __future__ import annotations

from service.orm.assets import Asset, Point
from service.orm.base import Base
from service.orm.bearings import Bearing
from service.orm.diagnoses import Diagnosis, DiagnosisJob, SignatureLibraryEntry
from service.orm.monitoring import Alarm, AlarmRule, WebhookDelivery, WebhookEndpoint
from service.orm.organizations import ApiKey, Organization
from service.orm.records import Record
from service.orm.ui_sessions import UiSession

__all__ = [
    "Alarm",
    "AlarmRule",
    "ApiKey",
    "Asset",
    "Base",
    "Bearing",
    "Diagnosis",
    "DiagnosisJob",
    "Organization",
    "Point",
    "Record",
    "SignatureLibraryEntry",
    "UiSession",
    "WebhookDelivery",
    "WebhookEndpoint",
]
