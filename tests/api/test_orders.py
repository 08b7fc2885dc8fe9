"""`GET /v1/maps/{map_id}/routes/{agv_id}/order`: the route as a VDA 5050 2.x order, its
updates after progress reports, and its errors."""

from __future__ import annotations

import itertools
import math
from datetime import datetime
from typing import Any

from fastapi.testclient import TestClient

from tests.support.api import assert_problem

MAP = "/v1/maps/paper-8x8"
ORDER = f"{MAP}/routes/R/order"


def plan(client: TestClient, agv_id: str = "R", start: int = 1, goal: int = 8) -> Any:
    r = client.post(f"{MAP}/routes", json={"agv_id": agv_id, "start": start, "goal": goal,
                                           "start_time": 0.0, "start_heading": "E"})
    assert r.status_code == 201, r.text
    return r.json()


def released_until(client: TestClient, agv_id: str = "R") -> int:
    value: int = client.get(f"{MAP}/routes/{agv_id}").json()["released_until"]
    return value


def test_order_of_a_fresh_route(client: TestClient) -> None:
    route = plan(client)
    r = client.get(ORDER)
    assert r.status_code == 200, r.text
    order = r.json()
    assert order["version"] == "2.0.0" and order["orderUpdateId"] == 0
    assert order["manufacturer"] == "agv-planner" and order["serialNumber"] == "R"
    assert order["orderId"].startswith("R-")
    stamp = datetime.fromisoformat(order["timestamp"].replace("Z", "+00:00"))
    assert stamp.utcoffset() is not None and stamp.utcoffset().total_seconds() == 0
    nodes, edges = order["nodes"], order["edges"]
    assert [n["nodeId"] for n in nodes] == [str(s["node"]) for s in route["steps"]]
    assert [n["sequenceId"] for n in nodes] == list(range(0, 16, 2))
    assert [e["sequenceId"] for e in edges] == list(range(1, 15, 2))
    assert nodes[0]["nodePosition"]["mapId"] == "paper-8x8"
    assert all(n["actions"] == [] for n in nodes) and all(e["actions"] == [] for e in edges)
    # Heading E is 0 rad; the nodes of row 0 are one spacing apart along +x.
    assert all(math.isclose(n["nodePosition"]["theta"], 0.0, abs_tol=1e-9) for n in nodes)
    xs = [n["nodePosition"]["x"] for n in nodes]
    assert all(b > a for a, b in itertools.pairwise(xs))
    assert edges[0]["edgeId"] == "1-2"
    assert (edges[0]["startNodeId"], edges[0]["endNodeId"]) == ("1", "2")
    assert edges[0]["length"] > 0 and edges[0]["maxSpeed"] > 0
    # The same order again; a second AGV's route is another order.
    assert client.get(ORDER).json()["orderId"] == order["orderId"]
    plan(client, "S", 57, 64)
    other = client.get(f"{MAP}/routes/S/order").json()
    assert other["orderId"] != order["orderId"]


def test_query_parameters(client: TestClient) -> None:
    plan(client)
    order = client.get(ORDER, params={"manufacturer": "acme", "serialNumber": "SN-7"}).json()
    assert (order["manufacturer"], order["serialNumber"]) == ("acme", "SN-7")


def test_released_flags_match_released_until(client: TestClient) -> None:
    plan(client)
    k = released_until(client)
    assert 0 < k < 7
    order = client.get(ORDER).json()
    assert [n["released"] for n in order["nodes"]] == [i <= k for i in range(8)]
    assert [e["released"] for e in order["edges"]] == [i + 1 <= k for i in range(7)]


def test_after_update_stitches_at_the_last_released_node(client: TestClient) -> None:
    plan(client)
    first = client.get(ORDER).json()
    k0 = released_until(client)
    assert client.get(ORDER, params={"after_update": 0}).status_code == 204
    r = client.post(f"{MAP}/agvs/R/progress", json={"node": 5})
    assert r.status_code == 200, r.text
    k1 = released_until(client)
    assert 0 < k0 < k1  # the demo map releases 3 steps ahead of the last report
    r = client.get(ORDER, params={"after_update": 0})
    assert r.status_code == 200, r.text
    update = r.json()
    assert update["orderUpdateId"] == 1 and update["orderId"] == first["orderId"]
    nodes = update["nodes"]
    assert nodes[0]["nodeId"] == first["nodes"][k0]["nodeId"]  # the stitching node
    assert nodes[0]["sequenceId"] == 2 * k0 and nodes[0]["released"]
    assert [n["sequenceId"] for n in nodes] == list(range(2 * k0, 16, 2))
    assert [e["sequenceId"] for e in update["edges"]] == list(range(2 * k0 + 1, 15, 2))
    assert [n["released"] for n in nodes] == [k0 + i <= k1 for i in range(len(nodes))]
    # Asking again answers the same update; nothing since update 1: 204.
    again = client.get(ORDER, params={"after_update": 0}).json()
    assert again["orderUpdateId"] == 1 and again["nodes"] == nodes
    assert client.get(ORDER, params={"after_update": 1}).status_code == 204


def test_unchanged_is_204(client: TestClient) -> None:
    plan(client)
    client.get(ORDER)
    r = client.get(ORDER, params={"after_update": 0})
    assert r.status_code == 204 and r.content == b""


def test_unknown_update_is_404(client: TestClient) -> None:
    plan(client)
    assert_problem(client.get(ORDER, params={"after_update": 0}), 404, "not-found")
    client.get(ORDER)
    assert_problem(client.get(ORDER, params={"after_update": 3}), 404, "not-found")
    assert_problem(client.get(ORDER, params={"after_update": -1}), 422, "validation-error")


def test_no_route_is_404(client: TestClient) -> None:
    assert_problem(client.get(ORDER), 404, "not-found")
    assert_problem(client.get("/v1/maps/nowhere/routes/R/order"), 404, "not-found")
