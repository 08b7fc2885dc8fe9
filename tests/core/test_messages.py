"""The core speaks the domain's words: no HTTP methods or paths in its messages; what a
client can do about an error is a `remedy` key the API layer words (app/api/errors.py)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.errors import REMEDIES
from app.core import NotFound
from app.core.registry import MapRegistry

CORE = Path(__file__).resolve().parents[2] / "app" / "core"
HTTP = re.compile(r"\b(GET|POST|PUT|PATCH|DELETE)\b|/v1/")


def _strings(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_no_http_in_core_messages() -> None:
    found = [f"{p.name}:{line}: {text!r}" for p in sorted(CORE.glob("*.py"))
             for line, text in _strings(p) if HTTP.search(text)]
    assert found == []


def test_every_remedy_the_core_names_is_worded_by_the_api() -> None:
    used = {m.group(1) for p in CORE.glob("*.py")
            for m in re.finditer(r'remedy="([a-z-]+)"', p.read_text())}
    assert used and used <= set(REMEDIES)


def test_the_core_names_the_remedy_the_api_words_it(client: TestClient) -> None:
    registry = MapRegistry()
    with pytest.raises(NotFound) as exc:
        registry.get("nowhere")
    assert (exc.value.detail, exc.value.remedy) == ("no map 'nowhere'", "list-maps")
    body = client.get("/v1/maps/nowhere").json()
    assert body["detail"] == "no map 'nowhere': GET /v1/maps lists the maps there are"
    grid = {"id": "twice", "grid": {"rows": 2, "cols": 2}}
    assert client.post("/v1/maps", json=grid).status_code == 201
    r = client.post("/v1/maps", json=grid)
    assert r.status_code == 409
    assert r.json()["detail"] == ("a map with id 'twice' already exists: DELETE it first or "
                                  "choose another id")
