"""The model package's imports point one way: no cycles between its modules, no hidden
(function-level) imports of sibling modules."""

from __future__ import annotations

import ast
from pathlib import Path

import sebic.model

MODEL_DIR = Path(sebic.model.__file__).parent
#: Function-level imports tolerated (none: every model module imports at its top).
ALLOWED_LOCAL: set[tuple[str, str]] = set()


def _imports() -> tuple[dict[str, set[str]], set[tuple[str, str]]]:
    graph: dict[str, set[str]] = {}
    local: set[tuple[str, str]] = set()
    for path in MODEL_DIR.glob("*.py"):
        if path.stem == "__init__":
            continue
        tree = ast.parse(path.read_text())
        top = set(tree.body)
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sebic.model"):
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                mods = {n.removeprefix("sebic.model.").split(".")[0] for n in names if n != "sebic.model"}
                mods = {m for m in mods if (MODEL_DIR / f"{m}.py").exists()}
                deps |= mods
                if node not in top:
                    local |= {(path.stem, f"sebic.model.{m}") for m in mods}
        graph[path.stem] = deps - {path.stem}
    return graph, local


def test_no_function_level_imports_of_model_modules() -> None:
    _, local = _imports()
    assert local <= ALLOWED_LOCAL, sorted(local - ALLOWED_LOCAL)


def test_no_import_cycles_between_model_modules() -> None:
    graph, _ = _imports()
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*path, node, dep]))
            if dep not in state:
                visit(dep, [*path, node])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])


def test_sensitivity_does_not_import_the_leg() -> None:
    graph, _ = _imports()
    assert "leg" not in graph["sensitivity"]
    assert "sensitivity" in graph["leg"]
