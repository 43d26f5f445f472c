"""service/ imports run one way: no module imports itself back through others, and the
record path is layered ingest -> diagnoses -> records (function-level imports included)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SERVICE_DIR = Path(__file__).resolve().parents[2] / "service"


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def import_graph(root: Path) -> dict[str, set[str]]:
    """Each module of the package at ``root`` and the package modules it imports, at any
    depth of its code (``from a import b`` counts ``a`` and, when it is a module, ``a.b``)."""
    files = {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        is_package = path.name == "__init__.py"
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(module, is_package, node)
                found.add(target)
                found.update(f"{target}.{alias.name}" for alias in node.names)
        # a module's own packages are already importing when it runs: not an edge
        ancestors = {module.rsplit(".", k)[0] for k in range(1, module.count(".") + 1)}
        graph[module] = {n for n in found if n in files and n != module and n not in ancestors}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (its modules in order, the first repeated), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def test_service_has_no_import_cycle() -> None:
    graph = import_graph(SERVICE_DIR)
    assert len(graph) > 100
    assert find_cycle(graph) is None


@pytest.mark.parametrize(
    ("lower", "higher"),
    [
        ("service.records", "service.diagnoses"),
        ("service.records", "service.ingest"),
        ("service.diagnoses", "service.ingest"),
    ],
)
def test_the_record_path_imports_downwards_only(lower: str, higher: str) -> None:
    graph = import_graph(SERVICE_DIR)
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        if (module == lower or module.startswith(lower + "."))
        and not module.endswith(".router")  # the routes sit on top of every service
        for target in targets
        if target == higher or target.startswith(higher + ".")
    )
    assert upward == []


def test_a_function_level_import_cycle_is_found(tmp_path: Path) -> None:
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "a.py").write_text("from pkg.sub import b\n")
    (package / "sub" / "b.py").write_text("def f():\n    from ..a import g\n")
    graph = import_graph(package)
    assert graph["pkg.sub.b"] == {"pkg.a"}
    assert find_cycle(graph) == ["pkg.a", "pkg.sub.b", "pkg.a"]
