"""Records are stored, not diagnosed, unless a test asks for the diagnosis."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _store_only(app, settings):  # type: ignore[no-untyped-def]
    # the diagnosis engine has its own tests; here a record is only stored (pending)
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})
