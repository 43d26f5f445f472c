"""model/ is a library on its own: installing bearing-cm pulls in numpy, scipy and numba
only, and importing the science loads no web, database, plotting or HDF5 code."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"
_SERVICE_ONLY = ("fastapi", "sqlalchemy", "pydantic", "psycopg", "matplotlib", "h5py", "httpx")


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[\[<>=!~; ]", r, maxsplit=1)[0].lower() for r in requirements}


def test_core_dependencies_are_the_science_only() -> None:
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    assert _names(project["dependencies"]) == {"numpy", "scipy", "numba"}
    service = _names(project["optional-dependencies"]["service"])
    assert {"fastapi", "sqlalchemy", "psycopg", "matplotlib", "h5py"} <= service


def test_importing_the_science_loads_no_service_library() -> None:
    code = (
        "import sys\n"
        "import model.bearing, model.signal, model.diagnosis\n"
        f"print(sorted(m for m in {_SERVICE_ONLY!r} if m in sys.modules))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert result.stdout.strip() == "[]", result.stdout + result.stderr
