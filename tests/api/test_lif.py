"""VDA LIF import (`POST /v1/maps` with `lif`): the layout's nodes and edges as a graph map
for one vehicle type (an edge and its reverse one two-way lane), its stations warm, and a
422 naming the field for a bad document."""

from __future__ import annotations

import copy
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.schemas.maps import LIF_EXAMPLE
from tests.support.api import assert_problem


def lif_map(client: TestClient, **changes: Any) -> Any:
    body = {**copy.deepcopy(LIF_EXAMPLE), **changes}
    return client.post("/v1/maps", json=body)


def test_a_layout_becomes_a_graph_map(client: TestClient) -> None:
    r = lif_map(client)
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["kind"] == "graph" and body["node_count"] == 3
    assert body["arc_count"] == 3  # A–B both ways, B → C one way
    assert body["stations"] == ["C"]
    geo = client.get("/v1/maps/hall-lif?include=geometry").json()
    lanes = {(a["from"], a["to"]): (a["length"], a["two_way"]) for a in geo["arcs"]}
    assert lanes == {("A", "B"): (2.0, True), ("B", "C"): (1.5, False)}
    route = client.post("/v1/maps/hall-lif/routes", json={
        "agv_id": "T1", "start": "A", "goal": "C", "start_time": 0.0}).json()
    assert [s["node"] for s in route["steps"]] == ["A", "B", "C"]
    assert route["stats"]["heuristic_warm"] is True  # C is a station
    back = client.post("/v1/maps/hall-lif/routes", json={
        "agv_id": "T2", "start": "C", "goal": "A", "start_time": 0.0})
    assert_problem(back, 409, "no-route")  # B → C is one way


def test_edges_for_other_vehicle_types_are_left_out(client: TestClient) -> None:
    doc = copy.deepcopy(LIF_EXAMPLE["lif"])
    doc["layouts"][0]["edges"][2]["vehicleTypeEdgeProperties"] = [
        {"vehicleTypeId": "forklift"}]
    r = lif_map(client, lif=doc)
    assert r.status_code == 201 and r.json()["arc_count"] == 2
    other = lif_map(client, id="for-forklift", lif=doc, vehicle_type_id="forklift")
    assert other.status_code == 201 and other.json()["arc_count"] == 1


def _broken(path: list[Any], value: Any) -> dict[str, Any]:
    doc = copy.deepcopy(LIF_EXAMPLE["lif"])
    at: Any = doc
    for key in path[:-1]:
        at = at[key]
    if value is KeyError:
        del at[path[-1]]
    else:
        at[path[-1]] = value
    return doc


@pytest.mark.parametrize(("path", "value", "field"), [
    (["layouts", 0, "edges", 1, "endNodeId"], "Z", "lif.layouts[0].edges[1].endNodeId"),
    (["layouts", 0, "nodes", 2, "nodePosition"], KeyError, "lif.layouts[0].nodes[2].nodePosition"),
    (["layouts", 0, "nodes", 0, "nodePosition", "x"], "left",
     "lif.layouts[0].nodes[0].nodePosition.x"),
    (["layouts", 0, "nodes", 1, "nodeId"], "A", "lif.layouts[0].nodes[1].nodeId"),
    (["layouts"], [], "lif.layouts"),
])
def test_a_bad_document_names_the_field(client: TestClient, path: list[Any], value: Any,
                                        field: str) -> None:
    body = assert_problem(lif_map(client, lif=_broken(path, value)), 422, "invalid-map")
    assert body["detail"].startswith(field), body["detail"]


def test_a_wrong_layout_or_vehicle_type_says_what_there_is(client: TestClient) -> None:
    body = assert_problem(lif_map(client, layout_id="L9"), 422, "invalid-map")
    assert "L9" in body["detail"] and "L1" in body["detail"]
    body = assert_problem(lif_map(client, vehicle_type_id="crane"), 422, "invalid-map")
    assert "crane" in body["detail"] and "tugger" in body["detail"]
    r = client.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2}, "layout_id": "L1"})
    assert_problem(r, 422, "validation-error")
