"""Cross-cutting behaviour: API keys, the body limit, FastAPI's own 404/405 as problems,
health and readiness, the problem catalogue, the web page and its static files, the
planning engine setting."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from app.api.routes import web
from app.core import engine
from app.settings import Settings
from tests.support.api import assert_problem
from tests.support.apps import make_app


@pytest.fixture
def keyed() -> TestClient:
    return TestClient(make_app(api_keys="key-1,key-2"))


def test_api_keys_required_on_v1(keyed: TestClient) -> None:
    r = keyed.get("/v1/maps")
    body = assert_problem(r, 401, "unauthorized")
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert "Authorization: Bearer" in body["detail"]
    for header in ("key-1", "Basic a2V5LTE=", "Bearer", "Bearer "):
        r = keyed.get("/v1/maps", headers={"Authorization": header})
        assert_problem(r, 401, "unauthorized")
        assert r.headers["www-authenticate"].startswith("Bearer")
    assert_problem(keyed.get("/v1/maps", headers={"Authorization": "Bearer nope"}), 403,
                   "forbidden")
    for key in ("key-1", "key-2"):
        ok = keyed.get("/v1/maps", headers={"Authorization": f"Bearer {key}"})
        assert ok.status_code == 200 and ok.json()["items"][0]["id"] == "paper-8x8"


def test_api_keys_are_checked_before_anything_else(keyed: TestClient) -> None:
    # A body that would be a 422, a path that would be a 404, a body that would be a 413.
    assert_problem(keyed.post("/v1/maps", content=b"{", headers={
        "content-type": "application/json"}), 401, "unauthorized")
    assert_problem(keyed.get("/v1/maps/nope/routes"), 401, "unauthorized")
    assert_problem(keyed.post("/v1/maps", content=b"x" * (9 * 2**20)), 401, "unauthorized")
    assert_problem(keyed.get("/v1/nothing-here", headers={"Authorization": "Bearer x"}), 403,
                   "forbidden")


def test_open_paths_without_keys(keyed: TestClient) -> None:
    for path in ("/healthz", "/readyz", "/docs", "/openapi.json", "/",
                 "/problems/no-route"):
        assert keyed.get(path).status_code == 200, path
    if (web.STATIC_DIR / "index.html").exists():
        names = [p.name for p in web.STATIC_DIR.iterdir() if p.is_file()]
        assert keyed.get(f"/static/{names[0]}").status_code == 200


def test_access_token_only_on_events(keyed: TestClient) -> None:
    assert_problem(keyed.get("/v1/maps?access_token=key-1"), 401, "unauthorized")
    assert_problem(keyed.get("/v1/maps/paper-8x8/events?access_token=nope"), 403,
                   "forbidden")
    body = assert_problem(keyed.get("/v1/maps/paper-8x8/events"), 401, "unauthorized")
    assert "access_token" in body["detail"]
    # (A valid token opens the stream: see tests/api/test_events.py.)


def test_without_keys_the_service_is_open(client: TestClient) -> None:
    assert client.get("/v1/maps").status_code == 200
    assert client.get("/v1/maps", headers={"Authorization": "Bearer anything"}
                      ).status_code == 200


def test_body_limit() -> None:
    c = TestClient(make_app(max_body_bytes=2048))
    body = assert_problem(c.post("/v1/maps", content=b" " * 4096, headers={
        "content-type": "application/json"}), 413, "payload-too-large")
    assert "4096 bytes" in body["detail"] and "2048" in body["detail"]

    def chunks() -> object:
        for _ in range(8):
            yield b" " * 512

    chunked = c.post("/v1/maps", content=chunks(),  # type: ignore[arg-type]
                     headers={"content-type": "application/json"})
    assert_problem(chunked, 413, "payload-too-large")
    small = c.post("/v1/maps", json={"id": "small", "grid": {"rows": 2, "cols": 2}})
    assert small.status_code == 201


def test_framework_errors_are_problems(client: TestClient) -> None:
    body = assert_problem(client.get("/nowhere"), 404, "not-found")
    assert body["instance"] == "/nowhere"
    r = client.put("/v1/maps/paper-8x8/routes")
    body = assert_problem(r, 405, "method-not-allowed")
    assert "GET" in r.headers["allow"] and "POST" in r.headers["allow"]
    assert "PUT" in body["detail"]
    wrong_type = client.get("/v1/maps/paper-8x8/events",
                            headers={"Last-Event-ID": "yesterday"})
    body = assert_problem(wrong_type, 422, "validation-error")
    assert body["errors"][0]["loc"] == ["header", "last-event-id"]


def test_unexpected_errors_are_problems_too() -> None:
    app = make_app()

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("secret internals")

    c = TestClient(app, raise_server_exceptions=False)
    body = assert_problem(c.get("/boom"), 500, "internal-error")
    assert "secret internals" not in body["detail"]


def test_health_and_readiness(client: TestClient) -> None:
    h = client.get("/healthz")
    assert h.status_code == 200 and h.json()["status"] == "ok" and h.json()["version"]
    assert client.get("/readyz").json() == {"status": "ready", "maps": 1, "role": "leader",
                                            "leader": None, "lag_s": 0.0}


def test_not_ready_while_shutting_down() -> None:
    app = make_app()
    with TestClient(app) as c:
        app.state.agv.ready = False
        r = c.get("/readyz")
        assert_problem(r, 503, "not-ready")
        assert r.headers["Retry-After"] == "5"  # every 503 says when to come back
        assert c.get("/healthz").status_code == 200


def test_problem_catalogue(client: TestClient) -> None:
    body = client.get("/problems/no-route").json()
    assert body["type"] == "/problems/no-route" and body["status"] == 409
    assert body["title"] and body["description"]
    missing = assert_problem(client.get("/problems/nothing"), 404, "not-found")
    assert "no-route" in missing["detail"]
    # Every type a test here meets is described.
    for kind in ("validation-error", "unknown-node", "limit-reached", "payload-too-large",
                 "planning-budget-exceeded", "unauthorized", "forbidden", "agv-bound"):
        assert client.get(f"/problems/{kind}").status_code == 200, kind


def test_web_page(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert "<html" in r.text.lower()


def test_web_page_placeholder(monkeypatch: pytest.MonkeyPatch, tmp_path: object) -> None:
    monkeypatch.setattr(web, "STATIC_DIR", web.Path(str(tmp_path)))
    c = TestClient(make_app())
    r = c.get("/")
    assert r.status_code == 200 and "/docs" in r.text


def test_docs_page(client: TestClient) -> None:
    r = client.get("/docs")
    assert r.status_code == 200 and "swagger" in r.text.lower()
    assert client.get("/openapi.json").json()["info"]["title"] == "agv-planner"


def test_settings_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    from app.settings import Settings

    monkeypatch.setenv("AGV_API_KEYS", " a , b ,")
    monkeypatch.setenv("AGV_DEMO_MAP", "false")
    monkeypatch.setenv("AGV_MAX_MAPS", "3")
    monkeypatch.setenv("AGV_PLANNING_MAX_SECONDS", "0.5")
    s = Settings()
    assert s.api_keys == ["a", "b"] and s.demo_map is False and s.max_maps == 3
    assert s.planning_max_seconds == 0.5
    with TestClient(__import__("app.main", fromlist=["create_app"]).create_app(s)) as c:
        assert c.get("/v1/maps", headers={"Authorization": "Bearer b"}).json() == {
            "items": []}


def test_async_transport_works() -> None:
    import asyncio

    async def main() -> int:
        transport = httpx.ASGITransport(app=make_app())
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
            return (await c.get("/v1/maps")).status_code

    assert asyncio.run(main()) == 200


def test_a_body_that_is_not_text(client: TestClient) -> None:
    r = client.post("/v1/maps", content=b"\xff\xfe\x00", headers={
        "content-type": "application/json"})
    body = assert_problem(r, 422, "validation-error")
    assert body["errors"][0]["loc"] == ["body"]


def test_heuristic_cache_size_comes_from_the_settings() -> None:
    # An empty cache is falsy (it has a length): the registry once swapped it for a
    # default one, and AGV_HEURISTIC_CACHE_MB had no effect.
    app = make_app(heuristic_cache_mb=3)
    registry = app.state.agv.registry
    assert registry.cache.max_bytes == 3 * 2**20
    assert registry.get("paper-8x8").cache is registry.cache


@pytest.mark.skipif(not engine.native_built(), reason="native engine not built")
def test_the_planning_engine_setting_is_the_registrys(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """AGV_PLANNING_ENGINE picks the registry's engine; every map plans with it, a map
    restored from the state file too (an engine is no part of a map's state). Two apps
    with different engines side by side in one process answer the same route."""
    monkeypatch.setenv("AGV_PLANNING_ENGINE", "python")
    assert Settings().planning_engine == "python"
    monkeypatch.delenv("AGV_PLANNING_ENGINE")
    path = str(tmp_path / "state.db")
    ask = {"agv_id": "A", "start": 1, "goal": 60, "start_time": 0.0, "start_heading": "E"}
    answers: dict[str, Any] = {}
    with TestClient(make_app(planning_engine="python", state_path=path)) as py, \
            TestClient(make_app(planning_engine="native")) as native:
        for name, c in (("python", py), ("native", native)):
            registry = c.app.state.agv.registry  # type: ignore[attr-defined]
            assert registry.engine.name == name
            assert registry.get("paper-8x8").engine == registry.engine
            r = c.post("/v1/maps/paper-8x8/routes", json=ask)
            assert r.status_code == 201, r.text
            answers[name] = (r.json()["arrival_time"], r.json()["steps"])
    assert answers["python"] == answers["native"]
    with TestClient(make_app(planning_engine="native", state_path=path)) as again:
        registry = again.app.state.agv.registry  # type: ignore[attr-defined]
        assert registry.get("paper-8x8").engine.name == "native"
        assert again.get("/v1/maps/paper-8x8/routes/A").json()["steps"] == answers["python"][1]
