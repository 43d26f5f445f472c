"""Every table of bearing-cm. Importing this module registers them on ``Base.metadata``."""

from __future__ import annotations

from service.orm.base import Base

__all__ = ["Base"]
