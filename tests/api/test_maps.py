"""`/v1/maps`: register (grid, graph, MovingAI), list, read (with geometry), delete, and
every error the contract names for them."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.support.api import HALL_A, PAPER_VEHICLE, assert_problem
from tests.support.apps import make_app


def test_demo_map_is_preloaded(client: TestClient) -> None:
    r = client.get("/v1/maps/paper-8x8")
    assert r.status_code == 200
    assert r.json() == {
        "id": "paper-8x8", "kind": "grid", "node_count": 64, "arc_count": 224, "rows": 8,
        "cols": 8, "spacing": 1.0, "vehicle": {**PAPER_VEHICLE, "length": 1.0},
        "execution": "timetable", "release_horizon": 3, "clock": None, "stations": [],
        "idle_agvs": "hold", "no_parking": [], "make_way_depth": 3, "make_way_timeout": 30.0,
        "agv_count": 0, "route_count": 0, "nodes": None, "arcs": None, "blocked_nodes": None,
    }


def test_demo_map_can_be_turned_off() -> None:
    with TestClient(make_app(demo_map=False)) as c:
        assert c.get("/v1/maps").json() == {"items": []}
        assert_problem(c.get("/v1/maps/paper-8x8"), 404, "not-found")


def test_create_grid_from_the_contract_example(client: TestClient) -> None:
    r = client.post("/v1/maps", json=HALL_A)
    assert r.status_code == 201, r.text
    assert r.headers["location"] == "/v1/maps/hall-a"
    body = r.json()
    # 63 nodes; 8x8 has 112 lanes, minus 4 at node 20, minus [3,4]: 107 lanes; one of them
    # one-way: 106 * 2 + 1 directed arcs.
    assert body["id"] == "hall-a" and body["kind"] == "grid"
    assert body["node_count"] == 63 and body["arc_count"] == 213
    assert (body["rows"], body["cols"], body["spacing"]) == (8, 8, 1.0)
    assert body["vehicle"] == {**PAPER_VEHICLE, "length": 1.0}  # 2·v·clearance
    assert (body["execution"], body["release_horizon"]) == ("timetable", 3)
    assert client.get("/v1/maps/hall-a").json() == body
    ids = [m["id"] for m in client.get("/v1/maps").json()["items"]]
    assert ids == ["paper-8x8", "hall-a"]


def test_geometry(client: TestClient) -> None:
    client.post("/v1/maps", json=HALL_A)
    body = client.get("/v1/maps/hall-a", params={"include": "geometry"}).json()
    nodes = {n["id"]: (n["x"], n["y"]) for n in body["nodes"]}
    assert len(nodes) == 63 and 20 not in nodes
    assert nodes[1] == (0.0, 7.0) and nodes[64] == (7.0, 0.0)
    assert body["blocked_nodes"] == [20]
    lanes = {(a["from"], a["to"]): a for a in body["arcs"]}
    assert len(lanes) == 107
    assert lanes[(9, 10)]["two_way"] is False
    assert (3, 4) not in lanes and (4, 3) not in lanes
    assert lanes[(1, 2)] == {"from": 1, "to": 2, "length": 1.0, "two_way": True}
    bad = client.get("/v1/maps/hall-a", params={"include": "everything"})
    assert_problem(bad, 422, "validation-error")


def test_create_graph_with_defaults(client: TestClient) -> None:
    r = client.post("/v1/maps", json={
        "nodes": [{"id": "A", "x": 0.0, "y": 0.0}, {"id": "B", "x": 3.0, "y": 4.0},
                  {"id": 7, "x": 3.0, "y": 0.0}],
        "arcs": [{"from": "A", "to": "B"}, {"from": "B", "to": 7, "length": 4.5,
                                             "two_way": False}],
    })
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["id"].startswith("map-") and r.headers["location"] == f"/v1/maps/{body['id']}"
    assert body["kind"] == "graph" and body["node_count"] == 3 and body["arc_count"] == 3
    assert body["rows"] is None and body["cols"] is None
    assert body["vehicle"] == {**PAPER_VEHICLE, "length": 1.0}  # the default profile
    geo = client.get(f"/v1/maps/{body['id']}?include=geometry").json()
    arcs = {(a["from"], a["to"]): a for a in geo["arcs"]}
    assert arcs[("A", "B")]["length"] == 5.0 and arcs[("A", "B")]["two_way"]
    assert arcs[("B", 7)] == {"from": "B", "to": 7, "length": 4.5, "two_way": False}
    assert geo["blocked_nodes"] is None


def test_create_movingai(client: TestClient) -> None:
    text = "type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n"
    r = client.post("/v1/maps", json={"id": "mai", "movingai": {"text": text}})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["kind"] == "grid" and (body["rows"], body["cols"]) == (3, 4)
    assert body["node_count"] == 10
    geo = client.get("/v1/maps/mai?include=geometry").json()
    assert geo["blocked_nodes"] == [6, 7]


def test_instantaneous_vehicle(client: TestClient) -> None:
    vehicle = {"speed": 1.0, "acceleration": None, "deceleration": None,
               "rotation_time": 0.0, "clearance": 0.5}
    r = client.post("/v1/maps", json={"id": "unit", "grid": {"rows": 2, "cols": 2},
                                      "vehicle": vehicle})
    assert r.status_code == 201 and r.json()["vehicle"] == {**vehicle, "length": 1.0}


def test_duplicate_id_is_a_conflict(client: TestClient) -> None:
    body = assert_problem(client.post("/v1/maps", json={"id": "paper-8x8",
                                                        "grid": {"rows": 2, "cols": 2}}),
                          409, "conflict")
    assert "paper-8x8" in body["detail"]


def test_invalid_maps(client: TestClient) -> None:
    dangling = client.post("/v1/maps", json={
        "nodes": [{"id": "A", "x": 0, "y": 0}], "arcs": [{"from": "A", "to": "Z"}]})
    assert "'Z'" in assert_problem(dangling, 422, "invalid-map")["detail"]
    short = client.post("/v1/maps", json={
        "nodes": [{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 2, "y": 0}],
        "arcs": [{"from": "A", "to": "B", "length": 1.0}]})
    assert "shorter than the straight line" in assert_problem(short, 422,
                                                               "invalid-map")["detail"]
    not_neighbours = client.post("/v1/maps", json={"grid": {"rows": 3, "cols": 3,
                                                            "blocked_arcs": [[1, 9]]}})
    assert "not grid neighbours" in assert_problem(not_neighbours, 422,
                                                   "invalid-map")["detail"]
    bad_text = client.post("/v1/maps", json={"movingai": {"text": "hello"}})
    assert_problem(bad_text, 422, "invalid-map")


def test_invalid_vehicle_says_what_works(client: TestClient) -> None:
    r = client.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2},
                                      "vehicle": {"speed": 2.0, "acceleration": 0.5,
                                                  "clearance": 0.5}})
    body = assert_problem(r, 422, "invalid-vehicle")
    assert "clearance ≥ 2" in body["detail"]


def test_schema_validation_names_the_field(client: TestClient) -> None:
    r = client.post("/v1/maps", json={"grid": {"rows": 0, "cols": 8}})
    body = assert_problem(r, 422, "validation-error")
    assert body["errors"][0]["loc"] == ["body", "grid", "rows"]
    assert body["detail"].startswith("body.grid.rows:")
    both = client.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2},
                                         "nodes": [{"id": 1, "x": 0, "y": 0}]})
    assert "exactly one" in assert_problem(both, 422, "validation-error")["detail"]
    typo = client.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2, "colls": 3}})
    assert assert_problem(typo, 422, "validation-error")["errors"][0]["loc"] == [
        "body", "grid", "colls"]
    bad_id = client.post("/v1/maps", json={"id": "a/b", "grid": {"rows": 2, "cols": 2}})
    assert assert_problem(bad_id, 422, "validation-error")["errors"][0]["loc"] == [
        "body", "id"]
    not_json = client.post("/v1/maps", content=b"{", headers={"content-type":
                                                              "application/json"})
    assert_problem(not_json, 422, "validation-error")


def test_map_over_the_size_limit() -> None:
    with TestClient(make_app(max_nodes=100)) as c:
        body = assert_problem(c.post("/v1/maps", json={"grid": {"rows": 11, "cols": 10}}),
                              422, "map-too-large")
        assert "at most 100 nodes" in body["detail"] and body["limit"] == 100
        graph = {"nodes": [{"id": i, "x": float(i), "y": 0.0} for i in range(101)]}
        assert_problem(c.post("/v1/maps", json=graph), 422, "map-too-large")
        text = "type octile\nheight 20\nwidth 20\nmap\n" + ("." * 20 + "\n") * 20
        assert_problem(c.post("/v1/maps", json={"movingai": {"text": text}}), 422,
                       "map-too-large")
        assert c.post("/v1/maps", json={"grid": {"rows": 10, "cols": 10}}).status_code == 201


def test_too_many_maps() -> None:
    with TestClient(make_app(max_maps=2)) as c:
        assert c.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2}}).status_code == 201
        body = assert_problem(c.post("/v1/maps", json={"grid": {"rows": 2, "cols": 2}}),
                              409, "limit-reached")
        assert "2 maps" in body["detail"]


def test_delete_map(client: TestClient) -> None:
    client.post("/v1/maps", json=HALL_A)
    r = client.delete("/v1/maps/hall-a")
    assert r.status_code == 204 and r.content == b""
    assert_problem(client.get("/v1/maps/hall-a"), 404, "not-found")
    assert_problem(client.delete("/v1/maps/hall-a"), 404, "not-found")
    assert_problem(client.get("/v1/maps/hall-a/routes"), 404, "not-found")
    # The id may be used again.
    assert client.post("/v1/maps", json=HALL_A).status_code == 201


def test_declared_stations_are_warm_from_the_first_route() -> None:
    with TestClient(make_app()) as c:
        body = {**HALL_A, "id": "stations", "stations": [57, "12"]}
        created = c.post("/v1/maps", json=body)
        assert created.status_code == 201, created.text
        assert created.json()["stations"] == [12, 57]
        first = c.post("/v1/maps/stations/routes", json={
            "agv_id": "A", "start": 1, "goal": 57, "start_time": 0.0}).json()
        assert first["stats"]["heuristic_warm"] is True
        other = c.post("/v1/maps/stations/routes", json={
            "agv_id": "B", "start": 2, "goal": 30, "start_time": 0.0}).json()
        assert other["stats"]["heuristic_warm"] is False  # not a station: built on demand
        assert c.get("/v1/maps/stations").json()["stations"] == [12, 57]


def test_stations_that_do_not_fit_are_refused_and_nothing_is_added() -> None:
    with TestClient(make_app(heuristic_cache_mb=1)) as c:
        grid = {"rows": 60, "cols": 60, "spacing": 1.0}
        body = {"id": "big", "grid": grid, "stations": list(range(1, 201))}
        r = assert_problem(c.post("/v1/maps", json=body), 422, "invalid-map")
        assert "200 stations" in r["detail"] and "AGV_HEURISTIC_CACHE_MB" in r["detail"]
        assert c.get("/v1/maps/big").status_code == 404
        assert assert_problem(c.post("/v1/maps", json={**HALL_A, "stations": [20]}), 422,
                              "unknown-node")
