"""SQLAlchemy 2 typed tables (``orm``, because ``model`` is the science package)."""

from service.orm.base import Base

__all__ = ["Base"]
