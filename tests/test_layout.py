"""model/ is pure science: it must not import the service layer, web or database code."""

from __future__ import annotations

import ast
from pathlib import Path

MODEL_DIR = Path(__file__).resolve().parent.parent / "model"

ALLOWED_TOP_LEVEL = {"numpy", "scipy", "numba", "model"}
FORBIDDEN = {
    "service",
    "fastapi",
    "starlette",
    "sqlalchemy",
    "alembic",
    "pydantic",
    "pydantic_settings",
    "httpx",
    "uvicorn",
    "requests",
    "psycopg",
    "sqlite3",
    "matplotlib",
    "h5py",
    "pandas",
    "multipart",
}


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
    return found


def _stdlib() -> frozenset[str]:
    import sys

    return frozenset(sys.stdlib_module_names)


def test_model_imports_only_stdlib_numpy_scipy() -> None:
    files = sorted(MODEL_DIR.rglob("*.py"))
    assert files, "model/ has no Python files"
    offenders = []
    for path in files:
        for lineno, name in _imports(path):
            top = name.split(".")[0]
            if top in FORBIDDEN or (top not in ALLOWED_TOP_LEVEL and top not in _stdlib()):
                offenders.append(f"{path.relative_to(MODEL_DIR.parent)}:{lineno}: {name}")
    assert offenders == []


def test_layout_check_catches_a_forbidden_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nfrom sqlalchemy import select\nfrom service.db import x\n")
    names = {name.split(".")[0] for _, name in _imports(bad)}
    assert names & FORBIDDEN == {"sqlalchemy", "service"}
