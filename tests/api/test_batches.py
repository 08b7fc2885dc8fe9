"""`/v1/maps/{map_id}/route-batches`: a wave planned together, dry runs, idempotent
retries, and every error path — each leaves the reservations exactly as they were."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem
from tests.support.apps import make_app

MAP = "/v1/maps/paper-8x8"
BATCHES = f"{MAP}/route-batches"
#: A parks at 3, on B's straight way from 1 to 8.
WAVE = [{"agv_id": "A", "start": 11, "goal": 3, "start_time": 0.0},
        {"agv_id": "B", "start": 1, "goal": 8, "start_time": 0.0, "start_heading": "E"}]


def held(c: TestClient) -> Any:
    return c.get(f"{MAP}/reservations").json()


def post(c: TestClient, requests: list[dict[str, Any]], **body: Any) -> Any:
    return c.post(BATCHES, json={"requests": requests, **body})


def test_a_batch_is_planned_and_committed(client: TestClient) -> None:
    r = post(client, WAVE)
    assert r.status_code == 201, r.text
    body = r.json()
    assert [i["agv_id"] for i in body["items"]] == ["A", "B"]
    stats = body["stats"]
    # A, the shorter trip, first; B drives round it where it parks, at 3.
    assert stats["planned"] == 2 and stats["order"] == ["A", "B"]
    assert stats["orders_tried"] == 1 and stats["searches"] == 4
    arrivals = [i["arrival_time"] for i in body["items"]]
    assert stats["sum_of_arrivals"] == sum(arrivals)
    assert stats["latest_arrival"] == max(arrivals)
    b = body["items"][1]
    assert 3 not in [s["node"] for s in b["steps"]]
    for item in body["items"]:
        assert client.get(f"{MAP}/routes/{item['agv_id']}").json() == item


def test_dry_run_answers_200_and_commits_nothing(client: TestClient) -> None:
    before = held(client)
    r = post(client, WAVE, dry_run=True)
    assert r.status_code == 200 and len(r.json()["items"]) == 2
    assert held(client) == before and client.get(f"{MAP}/routes").json() == {"items": []}


def test_no_order_fits_409_names_the_agvs(client: TestClient) -> None:
    assert client.put(f"{MAP}/agvs/X", json={"node": 8}).status_code == 200
    before = held(client)
    r = post(client, [*WAVE, {"agv_id": "C", "start": 20, "goal": 30, "start_time": 0.0}])
    body = assert_problem(r, 409, "no-route")
    assert body["agv_ids"] == ["B"] and "orders_tried" in body
    assert held(client) == before and client.get(f"{MAP}/routes").json() == {"items": []}


def test_an_idempotent_retry_replays_the_answer(client: TestClient) -> None:
    key = {"Idempotency-Key": "wave-1"}
    first = client.post(BATCHES, json={"requests": WAVE}, headers=key)
    assert first.status_code == 201
    windows = held(client)
    again = client.post(BATCHES, json={"requests": WAVE}, headers=key)
    assert again.status_code == 201 and again.json() == first.json()
    assert again.headers["Idempotent-Replayed"] == "true"
    assert held(client) == windows
    # Without the key it is a new batch: refused, A and B are bound to their goals now.
    body = assert_problem(post(client, WAVE), 409, "agv-bound")
    assert body["index"] == 0


def test_empty_and_duplicate_batches_are_422(client: TestClient) -> None:
    assert_problem(post(client, []), 422, "validation-error")
    body = assert_problem(post(client, [WAVE[0], {**WAVE[1], "agv_id": "A"}]), 422,
                          "invalid-request")
    assert "requests[1]" in body["detail"]
    assert held(client) == {"items": []}


def test_a_request_error_names_its_index(client: TestClient) -> None:
    before = held(client)
    body = assert_problem(post(client, [WAVE[0], {**WAVE[1], "goal": 99}]), 422,
                          "unknown-node")
    assert body["index"] == 1 and body["detail"].startswith("requests[1] (AGV 'B')")
    body = assert_problem(post(client, [{**WAVE[0], "replan": True}, WAVE[1]]), 422,
                          "invalid-request")
    assert body["index"] == 0
    body = assert_problem(post(client, [WAVE[0], {**WAVE[1], "dry_run": True}]), 422,
                          "invalid-request")
    assert body["index"] == 1
    assert_problem(post(client, [{**WAVE[0], "heading": "E"}]), 422, "validation-error")
    assert held(client) == before
    assert client.put(f"{MAP}/agvs/B", json={"node": 40}).status_code == 200
    before = held(client)
    body = assert_problem(post(client, WAVE), 409, "agv-bound")
    assert body["index"] == 1
    assert held(client) == before


def test_an_unknown_map_is_404(client: TestClient) -> None:
    assert_problem(client.post("/v1/maps/nope/route-batches", json={"requests": WAVE}),
                   404, "not-found")


def test_out_of_the_batch_budget_503_with_retry_after() -> None:
    with TestClient(make_app(batch_max_seconds=1e-9)) as c:
        r = post(c, WAVE)
        body = assert_problem(r, 503, "planning-budget-exceeded")
        assert r.headers["Retry-After"]
        assert body["planned"] == 0 and body["orders_tried"] == 0
        assert "AGV_BATCH_MAX_SECONDS" in body["detail"]
        assert held(c) == {"items": []}
