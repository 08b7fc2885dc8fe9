"""The layout the guide promises, read from the source (no import is run):

- no import cycle among the modules of `app/` — every import counts, at the top, inside
  a function, or only for type checking, since each is a dependency a reader must follow;
- the core (`app/core/`) imports no web framework or schema library;
- the core keeps no process-wide switch (such as the planning engine once was): no
  `global` statement rebinds a module's name at run time, and no function imports a
  module when it runs (to find such a switch, or anything else) — what planning depends
  on is handed to it (the engine: in the registry, the fleet and each PlanRequest).
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

APP = Path(__file__).resolve().parents[2] / "app"
#: What the core must not import (the API layer's job).
NOT_IN_CORE = ("fastapi", "pydantic", "pydantic_settings", "starlette", "uvicorn")


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for path in APP.rglob("*.py"):
        parts = path.relative_to(APP.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """The `app` modules a file imports (`from app.core import engine` is app.core.engine;
    a name that is not a module of its own, the package)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "app"}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and \
                node.module.split(".")[0] == "app":
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                if full in modules:
                    out.add(full)
                elif not alias.name.startswith("_engine"):  # (the compiled extension)
                    out.add(node.module)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_among_app_modules() -> None:
    modules = _modules()
    graph = {name: _imports(path, modules) - {name} for name, path in modules.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_one() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_core_imports_no_web_framework() -> None:
    offending = []
    for path in sorted((APP / "core").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            offending += [f"{path.name}: {n}" for n in names
                          if n.split(".")[0] in NOT_IN_CORE]
    assert offending == []


def _switches(source: str, name: str = "<source>") -> list[str]:
    """A module's process-wide switches: its `global` statements (a module-level name
    rebound when a function runs) and the imports made inside a function (a dependency
    found at run time)."""
    found: list[str] = []

    def visit(node: ast.AST, function: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) \
                else function
            if isinstance(child, ast.Global):
                found.append(f"{name}:{child.lineno}: global {', '.join(child.names)}")
            elif isinstance(child, ast.Import | ast.ImportFrom) and function is not None:
                found.append(f"{name}:{child.lineno}: import in {function}()")
            visit(child, inner)

    visit(ast.parse(source, name), None)
    return found


def test_the_core_keeps_no_process_wide_switch() -> None:
    offending: list[str] = []
    for path in sorted((APP / "core").rglob("*.py")):
        offending += _switches(path.read_text(), str(path.relative_to(APP.parent)))
    assert offending == []


def test_the_switch_finder_finds_the_old_engine_switch() -> None:
    """What app/core/engine_choice.py was (the engine a process-wide global), and the
    run-time import heuristics once made to read it."""
    old = textwrap.dedent('''
        _selected = "native"

        def set_engine(name: str) -> None:
            global _selected
            _selected = name

        def _native() -> bool:
            from app.core.engine import selected
            return selected() == "native"
    ''')
    assert _switches(old) == ["<source>:5: global _selected",
                              "<source>:9: import in _native()"]
    assert _switches("try:\n    import x\nexcept ImportError:\n    x = None\n") == []
