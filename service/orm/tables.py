"""Every table of bearing-cm. Importing this module registers them on ``Base.metadata``."""

from __future__ import annotations

from service.orm.assets import Asset, Point
from service.orm.base import Base
from service.orm.bearings import Bearing
from service.orm.organizations import ApiKey, Organization
from service.orm.records import Record

# The diagnosis tables (diagnoses, signature libraries) register here:
# from service.orm.diagnoses import ...

__all__ = ["ApiKey", "Asset", "Base", "Bearing", "Organization", "Point", "Record"]
