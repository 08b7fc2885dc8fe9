"""`Idempotency-Key` on every write (POST, PUT, PATCH, DELETE): a retry with the same key
and body replays the first answer and commits nothing twice (also after a restart, with
AGV_STATE_PATH); another body is 422; the same key while the first request runs is 409;
keys are scoped by API key, method and path; 5xx answers are not kept; a change whose
answer was lost is never done twice."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

from fastapi.testclient import TestClient

from tests.support.api import assert_problem
from tests.support.apps import make_app

ROUTE = {"agv_id": "A", "start": 1, "goal": 8, "start_time": 0.0}


def windows(c: TestClient) -> int:
    return len(c.get("/v1/maps/paper-8x8/reservations").json()["items"])


def test_a_retry_replays_the_first_answer_and_commits_nothing_twice(client: TestClient
                                                                     ) -> None:
    key = {"Idempotency-Key": "7d0b7c39-route-A"}
    first = client.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key)
    assert first.status_code == 201
    held = windows(client)
    again = client.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key)
    assert again.status_code == 201 and again.json() == first.json()
    assert again.headers["Idempotent-Replayed"] == "true"
    assert again.headers["Location"] == first.headers["Location"]
    assert windows(client) == held
    # Without the key, the same request is a new one (and is refused: A is bound there).
    assert client.post("/v1/maps/paper-8x8/routes", json=ROUTE).status_code == 409


def test_another_body_with_the_same_key_is_422(client: TestClient) -> None:
    key = {"Idempotency-Key": "k-1"}
    assert client.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key).status_code == 201
    other = {**ROUTE, "goal": 16}
    body = assert_problem(client.post("/v1/maps/paper-8x8/routes", json=other, headers=key),
                          422, "idempotency-key-reused")
    assert "new key" in body["detail"]


def test_keys_are_scoped_by_path_and_api_key() -> None:
    with TestClient(make_app(api_keys=["k1", "k2"])) as c:
        one = {"Idempotency-Key": "same", "Authorization": "Bearer k1"}
        two = {"Idempotency-Key": "same", "Authorization": "Bearer k2"}
        assert c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=one).status_code == 201
        # Another caller's key of the same name is its own: a new request (refused: bound).
        r = c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=two)
        assert r.status_code == 409 and "Idempotent-Replayed" not in r.headers
        hold = {"agv_id": "crew", "node": 30, "start": 0.0, "end": 1.0}
        r = c.post("/v1/maps/paper-8x8/reservations", json=hold, headers=one)
        assert r.status_code == 201  # another path: another key


def test_a_refusal_is_replayed_too_but_a_5xx_is_not_kept() -> None:
    with TestClient(make_app(planning_max_expansions=1)) as c:
        key = {"Idempotency-Key": "budget"}
        far = {**ROUTE, "goal": 64}
        first = c.post("/v1/maps/paper-8x8/routes", json=far, headers=key)
        assert_problem(first, 503, "planning-budget-exceeded")
        again = c.post("/v1/maps/paper-8x8/routes", json=far, headers=key)
        assert again.status_code == 503 and "Idempotent-Replayed" not in again.headers
    with TestClient(make_app()) as c:
        key = {"Idempotency-Key": "bad"}
        bad = {**ROUTE, "goal": 999}
        first = c.post("/v1/maps/paper-8x8/routes", json=bad, headers=key)
        again = c.post("/v1/maps/paper-8x8/routes", json=bad, headers=key)
        assert first.status_code == again.status_code == 422
        assert again.headers["Idempotent-Replayed"] == "true"


def test_the_same_key_while_the_first_request_runs_is_409() -> None:
    app = make_app()
    fleet = app.state.agv.registry.get("paper-8x8")
    started, release = threading.Event(), threading.Event()
    plan = fleet.plan

    def slow_plan(*args, **kwargs):  # type: ignore[no-untyped-def]
        started.set()
        release.wait(10)
        return plan(*args, **kwargs)

    fleet.plan = slow_plan
    with TestClient(app) as c:
        key = {"Idempotency-Key": "slow"}
        answers = {}
        first = threading.Thread(target=lambda: answers.setdefault("first", c.post(
            "/v1/maps/paper-8x8/routes", json=ROUTE, headers=key)))
        first.start()
        assert started.wait(10)
        assert_problem(c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key), 409,
                       "idempotency-key-in-use")
        release.set()
        first.join(10)
        assert answers["first"].status_code == 201
        assert c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key).status_code == 201


def test_retries_across_a_restart(tmp_path: Path) -> None:
    path = str(tmp_path / "state.db")
    key = {"Idempotency-Key": "across"}
    with TestClient(make_app(state_path=path)) as c:
        first = c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key)
        assert first.status_code == 201
    with TestClient(make_app(state_path=path)) as c:
        held = windows(c)
        again = c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key)
        assert again.status_code == 201 and again.json() == first.json()
        assert windows(c) == held
    # The service stopped after the change but before its answer was kept: the retry is
    # told so, and nothing is done twice.
    with sqlite3.connect(path) as db:
        db.execute("UPDATE idempotency SET status = NULL, headers = NULL, body = NULL")
    with TestClient(make_app(state_path=path)) as c:
        assert_problem(c.post("/v1/maps/paper-8x8/routes", json=ROUTE, headers=key), 409,
                       "idempotent-answer-lost")
        assert windows(c) == held


def test_answers_expire() -> None:
    with TestClient(make_app(idempotency_ttl_hours=1 / 3600)) as c:  # one second
        key = {"Idempotency-Key": "short"}
        hold = {"agv_id": "crew", "node": 30, "start": 0.0, "end": 1.0}
        first = c.post("/v1/maps/paper-8x8/reservations", json=hold, headers=key)
        assert c.post("/v1/maps/paper-8x8/reservations", json=hold, headers=key
                      ).json()["id"] == first.json()["id"]
        time.sleep(1.1)
        again = c.post("/v1/maps/paper-8x8/reservations", json=hold, headers=key)
        assert again.status_code == 201 and "Idempotent-Replayed" not in again.headers
        assert again.json()["id"] != first.json()["id"]  # carried out anew


def test_a_bad_key_is_422(client: TestClient) -> None:
    r = client.post("/v1/maps/paper-8x8/routes", json=ROUTE,
                    headers={"Idempotency-Key": "x" * 300})
    assert "Idempotency-Key" in assert_problem(r, 422, "validation-error")["detail"]


def test_put_patch_and_delete_take_a_key_too(client: TestClient) -> None:
    """Every write method: a retried DELETE replays its 204 (not a 404), a PUT and a
    PATCH their first answers; the method is part of the key's scope."""
    assert client.post("/v1/maps/paper-8x8/routes", json=ROUTE).status_code == 201
    key = {"Idempotency-Key": "delete-A"}
    assert client.delete("/v1/maps/paper-8x8/routes/A", headers=key).status_code == 204
    again = client.delete("/v1/maps/paper-8x8/routes/A", headers=key)
    assert again.status_code == 204 and again.headers["Idempotent-Replayed"] == "true"
    put = {"Idempotency-Key": "put-D"}
    first = client.put("/v1/maps/paper-8x8/agvs/D", json={"node": 40}, headers=put)
    assert first.status_code in (200, 201), first.text
    replayed = client.put("/v1/maps/paper-8x8/agvs/D", json={"node": 40}, headers=put)
    assert replayed.json() == first.json() and replayed.headers["Idempotent-Replayed"]
    patched = client.patch("/v1/maps/paper-8x8/agvs/D", json={"movable": True},
                           headers={"Idempotency-Key": "put-D"})  # same key, other method
    assert patched.status_code == 200 and "Idempotent-Replayed" not in patched.headers
