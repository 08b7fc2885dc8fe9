"""VDA 5050 through the REST API: binding an AGV to a vehicle (`PATCH …/agvs`, confirmed
maps only), `connection` and `last_error`, the rejection counter, `DELETE …?stop=now`, and
the cut of a bound AGV's route (always at `released_until`, then the update without a
horizon)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem
from tests.support.apps import make_app

BINDING = {"manufacturer": "acme", "serial_number": "A1"}


def confirmed(client: TestClient, map_id: str = "hall") -> str:
    r = client.post("/v1/maps", json={
        "id": map_id, "grid": {"rows": 1, "cols": 8}, "execution": "confirmed",
        "vehicle": {"speed": 1.0, "acceleration": None, "deceleration": None,
                    "rotation_time": 0.0, "clearance": 0.25, "length": 0.9}})
    assert r.status_code == 201, r.text
    return f"/v1/maps/{map_id}"


def bound(client: TestClient, base: str, agv: str = "A", node: int = 1) -> dict[str, Any]:
    assert client.put(f"{base}/agvs/{agv}", json={"node": node}).status_code == 200
    r = client.patch(f"{base}/agvs/{agv}", json={"vda5050": BINDING})
    assert r.status_code == 200, r.text
    body: dict[str, Any] = r.json()
    return body


def test_binding_shows_and_needs_a_confirmed_map(client: TestClient) -> None:
    client.put("/v1/maps/paper-8x8/agvs/T", json={"node": 1})
    assert_problem(client.patch("/v1/maps/paper-8x8/agvs/T", json={"vda5050": BINDING}),
                   422, "invalid-request")
    base = confirmed(client)
    body = bound(client, base)
    assert body["vda5050"] == BINDING and body["connection"] is None
    assert body["last_error"] is None
    assert client.get(f"{base}/agvs/A").json()["vda5050"] == BINDING
    assert_problem(client.patch(f"{base}/agvs/Nobody", json={"vda5050": BINDING}), 404,
                   "not-found")
    assert client.patch(f"{base}/agvs/A", json={"vda5050": None}).json()["vda5050"] is None


def test_connection_and_last_error_are_the_bridges(client: TestClient) -> None:
    base = confirmed(client)
    client.put(f"{base}/agvs/U", json={"node": 8})
    assert_problem(client.patch(f"{base}/agvs/U", json={"connection": "ONLINE"}), 422,
                   "invalid-request")  # not bound
    bound(client, base)
    r = client.patch(f"{base}/agvs/A", json={"connection": "CONNECTIONBROKEN",
                                             "last_error": "validationError: too far"})
    assert r.status_code == 200, r.text
    assert r.json()["connection"] == "CONNECTIONBROKEN"
    assert r.json()["last_error"] == "validationError: too far"
    assert_problem(client.patch(f"{base}/agvs/A", json={"connection": "GONE"}), 422,
                   "validation-error")
    fleet = client.app.state.agv.registry.get("hall")  # type: ignore[attr-defined]
    events, _ = fleet.events.export()
    assert [e.data for e in events if e.type == "agv.connection"] == [
        {"agv_id": "A", "connection": "CONNECTIONBROKEN"}]
    metrics = client.get("/metrics").text
    assert 'agv_vda5050_order_rejections_total{map="hall"} 1.0' in metrics
    # Absent fields stay as they are; null clears the error.
    assert client.patch(f"{base}/agvs/A", json={"movable": True}).json()["connection"] == \
        "CONNECTIONBROKEN"
    assert client.patch(f"{base}/agvs/A", json={"last_error": None}).json()["last_error"] \
        is None


def test_stop_now_is_for_bound_agvs_and_sends_no_more_updates(client: TestClient) -> None:
    base = confirmed(client)
    client.put(f"{base}/agvs/U", json={"node": 8})
    client.post(f"{base}/routes", json={"agv_id": "U", "goal": 5, "start_time": 0.0})
    assert_problem(client.delete(f"{base}/routes/U", params={"stop": "now"}), 422,
                   "invalid-request")
    bound(client, base)
    r = client.post(f"{base}/routes", json={"agv_id": "A", "goal": 4, "start_time": 0.0})
    assert r.status_code == 201, r.text
    assert client.get(f"{base}/routes/A/order").status_code == 200
    assert client.delete(f"{base}/routes/A", params={"stop": "now"}).status_code == 204
    route = client.get(f"{base}/routes/A").json()
    assert route["stop_now"] is True and route["cancelled"] is True
    assert len(route["steps"]) == route["released_until"] + 1  # what was released stays
    assert client.get(f"{base}/routes/A/order", params={"after_update": 0}).status_code \
        == 204


def test_a_bound_agvs_cut_ends_at_its_release_and_is_an_update(client: TestClient) -> None:
    base = confirmed(client)
    bound(client, base)
    r = client.post(f"{base}/routes", json={"agv_id": "A", "goal": 8, "start_time": 0.0})
    assert r.status_code == 201, r.text
    first = client.get(f"{base}/routes/A/order").json()
    assert any(not n["released"] for n in first["nodes"])  # a horizon
    assert client.delete(f"{base}/routes/A").status_code == 204
    cut = client.get(f"{base}/routes/A").json()
    update = client.get(f"{base}/routes/A/order", params={"after_update": 0}).json()
    assert update["orderUpdateId"] == 1
    assert all(n["released"] for n in update["nodes"])  # no horizon any more
    assert int(update["nodes"][-1]["nodeId"]) == cut["steps"][-1]["node"]


def test_the_binding_survives_a_restart(tmp_path: Path) -> None:
    path = str(tmp_path / "state.sqlite")
    with TestClient(make_app(state_path=path)) as client:
        base = confirmed(client)
        bound(client, base)
        client.patch(f"{base}/agvs/A", json={"connection": "ONLINE", "last_error": "x"})
    with TestClient(make_app(state_path=path)) as client:
        agv = client.get(f"{base}/agvs/A").json()
        assert agv["vda5050"] == BINDING and agv["connection"] == "ONLINE"
        assert agv["last_error"] == "x"


def test_a_bound_agvs_first_theta_is_the_heading_it_reported(client: TestClient) -> None:
    base = confirmed(client)
    bound(client, base)
    client.post(f"{base}/routes", json={"agv_id": "A", "goal": 3, "start_time": 0.0})
    first = client.get(f"{base}/routes/A/order").json()["nodes"][0]["nodePosition"]
    assert "theta" not in first  # unknown: left out, never null
    for step, node in ((1, 2), (2, 3)):
        r = client.post(f"{base}/agvs/A/progress",
                        json={"node": node, "step": step, "time": float(step),
                              "heading": 3.14159})
        assert r.status_code == 200, r.text
    client.post(f"{base}/routes", json={"agv_id": "A", "goal": 1, "start_time": 3.0})
    first = client.get(f"{base}/routes/A/order").json()["nodes"][0]["nodePosition"]
    assert first["theta"] == 3.14159
