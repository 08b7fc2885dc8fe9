"""`/metrics`: Prometheus text format, requests by route template and status, problems by
type, planning time and expansions, what each map holds, re-timings; behind the API keys."""

from __future__ import annotations

from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from tests.support.apps import make_app


def samples(c: TestClient) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    r = c.get("/metrics")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    return {(s.name, tuple(sorted(s.labels.items()))): s.value
            for fam in text_string_to_metric_families(r.text) for s in fam.samples}


def test_requests_problems_planning_and_maps_are_counted(client: TestClient) -> None:
    ok = client.post("/v1/maps/paper-8x8/routes", json={"agv_id": "A", "start": 1,
                                                        "goal": 8, "start_time": 0.0})
    assert ok.status_code == 201
    refused = client.post("/v1/maps/paper-8x8/routes", json={"agv_id": "B", "start": 2,
                                                             "goal": 8, "start_time": 0.0})
    assert refused.status_code == 409
    assert client.get("/v1/maps/nowhere").status_code == 404
    m = samples(client)
    route = "/v1/maps/{map_id}/routes"
    assert m[("agv_http_requests_total", (("method", "POST"), ("route", route),
                                          ("status", "201")))] == 1
    assert m[("agv_http_requests_total", (("method", "POST"), ("route", route),
                                          ("status", "409")))] == 1
    assert m[("agv_http_request_duration_seconds_count", (("method", "POST"),
                                                          ("route", route)))] == 2
    assert m[("agv_problems_total", (("type", "no-route"),))] == 1
    assert m[("agv_problems_total", (("type", "not-found"),))] == 1
    assert m[("agv_planning_seconds_count", (("algorithm", "sipp"),
                                             ("heuristic", "exact")))] == 1
    assert m[("agv_planning_expanded_states_sum", (("algorithm", "sipp"),
                                                   ("heuristic", "exact")))] > 0
    assert m[("agv_routes", (("map", "paper-8x8"),))] == 1
    assert m[("agv_agvs", (("map", "paper-8x8"),))] == 1
    assert m[("agv_windows", (("map", "paper-8x8"),))] == len(ok.json()["steps"]) * 2 - 1
    assert m[("agv_retimings_total", (("map", "paper-8x8"),))] == 0


def test_retimings_are_counted() -> None:
    with TestClient(make_app()) as c:
        c.post("/v1/maps", json={"id": "line", "grid": {"rows": 1, "cols": 5},
                                 "execution": "confirmed"})
        for agv, start, goal, t in (("Y", 2, 5, 0.0), ("X", 1, 4, 0.0)):
            assert c.post("/v1/maps/line/routes", json={
                "agv_id": agv, "start": start, "goal": goal, "start_time": t}
            ).status_code == 201, agv
        r = c.post("/v1/maps/line/agvs/Y/delay", json={"until": 30.0})
        assert r.status_code == 200 and r.json()["retimed"]
        assert set(r.json()["retimed"]) == {"X", "Y"}  # Y itself, and X behind it
        assert samples(c)[("agv_retimings_total", (("map", "line"),))] == 2


def test_metrics_follow_the_api_keys() -> None:
    with TestClient(make_app(api_keys=["k1"])) as c:
        assert c.get("/metrics").status_code == 401
        assert c.get("/metrics", headers={"Authorization": "Bearer nope"}).status_code == 403
        r = c.get("/metrics", headers={"Authorization": "Bearer k1"})
        assert r.status_code == 200 and "agv_http_requests_total" in r.text
        assert 'status="401"' in r.text  # the refused scrape was counted too
