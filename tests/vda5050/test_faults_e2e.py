"""Faults on real parts (mosquitto, vda-5050-lib vehicles, `agv-planner serve`, the
bridge): a vehicle paused by an operator, a cancelled route, the bridge killed and started
again, the broker gone for 3 s. None of them may release a step early: after each, the
service's routes are conflict-free by the independent checker and the vehicles' reported
positions kept their distance."""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Iterator

import pytest

from tests.support.checker import find_conflicts
from tests.vda5050.fleet import MAKER, Floor, grid_spec
from tests.vda5050.harness import BridgeProcess, mosquitto_path, npm_ready
from tests.vda5050.test_fleet_e2e import (
    COLS,
    EAST,
    POSITION_TOLERANCE,
    ROWS,
    WALL,
    WEST,
    _shuttle,
)

pytestmark = pytest.mark.slow

#: A 3×6 grid whose middle row is a one-lane corridor (rows 0 and 2 walled in columns
#: 1-4): whoever enters it first leads, the other follows.
CORRIDOR_COLS = 6


def cnode(row: int, col: int) -> int:
    return row * CORRIDOR_COLS + col + 1


CORRIDOR_WALL = [cnode(r, c) for r in (0, 2) for c in range(1, CORRIDOR_COLS - 1)]


@contextlib.contextmanager
def _floor(spec: dict[str, object], starts: dict[str, int], spread: float = 0.3,
           solo: tuple[str, ...] = (), unbound: tuple[str, ...] = (),
           dead_url_first: bool = False) -> Iterator[Floor]:
    missing = "mosquitto is not installed (apt-get install mosquitto; .ci/run does)" \
        if mosquitto_path() is None else npm_ready()
    if missing:
        pytest.skip(missing)
    floor = Floor(spec, starts, spread, solo, unbound=unbound,
                  dead_url_first=dead_url_first)
    try:
        floor.start()
        yield floor
    finally:
        floor.stop()


@pytest.fixture
def corridor() -> Iterator[Floor]:
    # Vehicles at both west corners; no spread of speeds, so that the leader stays ahead.
    spec = grid_spec("corridor", 3, CORRIDOR_COLS, CORRIDOR_WALL)
    with _floor(spec, {"L": cnode(1, 0), "F": cnode(0, 0)}, spread=0.0) as floor:
        yield floor


@pytest.fixture
def corridor_unbound() -> Iterator[Floor]:
    """One vehicle, N, whose AGV is bound only once the bridge runs; the bridge's first
    base URL leads nowhere (it moves on to the next)."""
    spec = grid_spec("corridor", 3, CORRIDOR_COLS, CORRIDOR_WALL)
    with _floor(spec, {"N": cnode(1, 0)}, spread=0.0, unbound=("N",),
                dead_url_first=True) as floor:
        yield floor


@pytest.fixture
def corridor_solo_leader() -> Iterator[Floor]:
    spec = grid_spec("corridor", 3, CORRIDOR_COLS, CORRIDOR_WALL)
    with _floor(spec, {"L": cnode(1, 0), "F": cnode(0, 0)}, spread=0.0, solo=("L",)) \
            as floor:
        yield floor


@pytest.fixture
def grid() -> Iterator[Floor]:
    with _floor(grid_spec("floor", ROWS, COLS, WALL), dict(WEST)) as floor:
        yield floor


def _wait(what: object, timeout: float, why: str, floor: Floor) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if what():  # type: ignore[operator]
            return
        time.sleep(0.05)
    raise AssertionError(f"{why} within {timeout} s\n{floor.logs()}")


def _check(floor: Floor) -> None:
    conflicts = find_conflicts(None, floor.checker_profile(), floor.checker_routes())
    assert conflicts == [], conflicts[:5]
    assert floor.observer.min_separation() >= 1.0 - POSITION_TOLERANCE


def test_a_paused_vehicle_holds_the_one_behind_until_it_drives_again(corridor: Floor
                                                                      ) -> None:
    floor = corridor
    floor.errand("L", cnode(0, CORRIDOR_COLS - 1))
    floor.errand("F", cnode(2, CORRIDOR_COLS - 1))
    # Pause the leader in the corridor, as an operator would (startPause from outside).
    _wait(lambda: (floor.observer.last_state("L") or {}).get("lastNodeId") == str(cnode(1, 2)),
          20, "the leader did not reach the corridor", floor)
    floor.observer.instant(MAKER, "L", "startPause")
    _wait(lambda: (floor.observer.last_state("L") or {}).get("paused") is True, 10,
          "the leader did not pause", floor)
    stopped = int((floor.observer.last_state("L") or {})["lastNodeId"])  # (1,2) or (1,3)
    _wait(lambda: floor.api.get_route(floor.map_id, "F").blocked is not None, 10,
          "the follower's route did not get blocked by the breakdown", floor)
    time.sleep(3.0)
    leader = floor.observer.last_state("L") or {}
    assert leader.get("paused") is True and leader.get("lastNodeId") == str(stopped)
    # The follower stood behind it the whole time: never at the leader's node or past it.
    follower = floor.api.get_route(floor.map_id, "F")
    reached = follower.steps[follower.reported].node
    assert isinstance(reached, int)
    column = (reached - 1) % CORRIDOR_COLS
    assert column < (stopped - 1) % CORRIDOR_COLS, (reached, stopped)
    floor.observer.instant(MAKER, "L", "stopPause")
    floor.wait_done(["L", "F"], 30)
    _check(floor)


def test_a_cancelled_route_ends_where_it_was_released(corridor: Floor) -> None:
    floor = corridor
    route = floor.errand("L", cnode(2, CORRIDOR_COLS - 1))
    _wait(lambda: floor.api.get_route(floor.map_id, "L").reported >= 1, 20,
          "the vehicle did not start", floor)
    floor.api.release_route(floor.map_id, "L")  # cut at its released_until step
    cut = floor.api.get_route(floor.map_id, "L") if floor.api.get_agv(
        floor.map_id, "L").state == "routed" else None
    end = str(cut.steps[-1].node) if cut is not None else None
    _wait(lambda: floor.api.get_agv(floor.map_id, "L").state == "idle", 20,
          "the cut route did not end with the AGV idle", floor)
    stands = floor.api.get_agv(floor.map_id, "L").node
    assert stands != route["goal"]
    assert end is None or str(stands) == end
    # The vehicle finished the order there (the update without a horizon), and takes
    # the next route from there.
    _wait(lambda: not (floor.observer.last_state("L") or {}).get("nodeStates")
          and (floor.observer.last_state("L") or {}).get("lastNodeId") == str(stands),
          10, "the vehicle did not finish the cut order", floor)
    floor.errand("L", cnode(0, CORRIDOR_COLS - 1))
    floor.wait_done(["L"], 30)


def _same_update_same_content(floor: Floor) -> None:
    """No update id was ever published twice with different content."""
    seen: dict[tuple[str, str, int], str] = {}
    for topic, message in floor.observer.published:
        if not topic.endswith("/order"):
            continue
        key = (message["serialNumber"], message["orderId"], message["orderUpdateId"])
        content = json.dumps([message["nodes"], message["edges"]], sort_keys=True)
        # The first node's theta of update 0 is the vehicle's heading when it was sent.
        assert seen.setdefault(key, content) == content or key[2] == 0, key


def test_bridge_killed_and_broker_gone_for_3_s(grid: Floor) -> None:
    floor = grid
    legs = {"done": False}

    def faults() -> None:
        time.sleep(3.0)
        floor.bridge.stop(kill=True)  # a crash: no clean disconnect
        time.sleep(1.0)
        floor.bridge.close()
        floor.bridge = BridgeProcess(str(floor.api.http.base_url), floor.broker)
        floor.bridge.start()
        time.sleep(5.0)
        floor.broker.stop()
        time.sleep(3.0)
        floor.broker.start()
        legs["done"] = True

    thread = threading.Thread(target=faults)
    thread.start()
    try:
        _shuttle(floor, legs=2, timeout=120)
    finally:
        thread.join()
    assert legs["done"]
    assert len(floor.finished) == 12
    _check(floor)
    _same_update_same_content(floor)
    assert {a.agv_id: a.connection for a in floor.api.list_agvs(floor.map_id)} == \
        dict.fromkeys(EAST, "ONLINE")


def test_a_vehicle_gone_mid_route_keeps_what_it_holds(corridor_solo_leader: Floor) -> None:
    floor = corridor_solo_leader
    floor.errand("L", cnode(0, CORRIDOR_COLS - 1))
    floor.errand("F", cnode(2, CORRIDOR_COLS - 1))
    _wait(lambda: floor.api.get_route(floor.map_id, "L").reported >= 2, 20,
          "the leader did not get into the corridor", floor)
    floor.solo_agvs["L"].stop(kill=True)  # its process dies: the broker sends its last will
    _wait(lambda: floor.api.get_agv(floor.map_id, "L").connection == "CONNECTIONBROKEN", 10,
          "the bridge did not write CONNECTIONBROKEN", floor)
    leader = floor.api.get_route(floor.map_id, "L")
    time.sleep(2.0)
    # Nothing was freed behind the vehicle that went away, so the follower was not
    # released onto the node it was last seen at (nor past it).
    assert floor.api.get_route(floor.map_id, "L").reported == leader.reported
    follower = floor.api.get_route(floor.map_id, "F")
    held = leader.steps[leader.reported].node
    assert held not in [s.node for s in follower.steps[: follower.released_until + 1]]
    # An operator takes it off the floor: the follower goes on and finishes.
    floor.api.remove_agv(floor.map_id, "L")
    floor.wait_done(["F"], 30)


def test_stop_now_sends_cancel_order_and_keeps_what_was_released(corridor: Floor) -> None:
    floor = corridor
    floor.errand("L", cnode(0, CORRIDOR_COLS - 1))
    _wait(lambda: floor.api.get_route(floor.map_id, "L").reported >= 1, 20,
          "the vehicle did not start", floor)
    floor.api.release_route(floor.map_id, "L", stop_now=True)
    _wait(lambda: not (floor.observer.last_state("L") or {}).get("nodeStates")
          and not (floor.observer.last_state("L") or {}).get("driving"), 10,
          "the vehicle did not stop on cancelOrder", floor)
    cancels = [m for t, m in floor.observer.published if t.endswith("/instantActions")
               and m["actions"][0]["actionType"] == "cancelOrder"]
    assert cancels, floor.logs()
    time.sleep(1.0)
    route = floor.api.get_route(floor.map_id, "L")  # still held: it stopped somewhere
    assert route.stop_now and route.reported < len(route.steps) - 1
    state = floor.observer.last_state("L") or {}
    # The operator says where it stands: the AGV is idle there, its route gone.
    floor.api.set_agv_idle(floor.map_id, "L", int(state["lastNodeId"]))
    assert floor.api.get_agv(floor.map_id, "L").state == "idle"


def test_a_binding_made_while_the_bridge_runs_is_served_past_a_dead_url(
        corridor_unbound: Floor) -> None:
    floor = corridor_unbound
    time.sleep(1.0)  # the bridge is up and has looked at the map once
    floor.bind("N")
    floor.errand("N", cnode(0, CORRIDOR_COLS - 1))
    floor.wait_done(["N"], 30)
    assert floor.api.get_agv(floor.map_id, "N").connection == "ONLINE"
    assert f"trying {floor.service.url}" in floor.bridge.output()
