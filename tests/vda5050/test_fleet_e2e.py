"""End to end on real parts started here: Debian's mosquitto, six virtual AGVs of npm
vda-5050-lib 1.4.0 (random per-edge speeds, ±30 %), a real `agv-planner serve` with a
confirmed map, and the bridge `agv-planner vda5050` between them. No part is mocked.

The map: a 6×7 grid split by a wall with two one-lane gaps (corridors). Each vehicle
shuttles between its own slot on the west edge and one on the east edge, so every route
crosses the others and goes through a gap."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from tests.support.checker import find_conflicts
from tests.vda5050.fleet import MAKER, Floor, grid_spec
from tests.vda5050.harness import Schemas, mosquitto_path, npm_ready

pytestmark = pytest.mark.slow

ROWS, COLS = 6, 7
#: How far apart two vehicles' reported positions may come, below one cell spacing: the
#: positions are sampled (every 0.1 s at up to 2.6 m/s) and the vehicle may be 0.5 m off
#: a node it reports (the library's default tolerance).
POSITION_TOLERANCE = 0.5


def node(row: int, col: int) -> int:
    return row * COLS + col + 1


WALL = [node(r, 3) for r in range(ROWS) if r not in (1, 4)]
WEST = {f"V{i}": node(i, 0) for i in range(ROWS)}
EAST = {f"V{i}": node(ROWS - 1 - i, COLS - 1) for i in range(ROWS)}


def _parts_missing() -> str | None:
    if mosquitto_path() is None:
        return "mosquitto is not installed (apt-get install mosquitto; .ci/run does)"
    return npm_ready()


@pytest.fixture
def floor() -> Iterator[Floor]:
    missing = _parts_missing()
    if missing:
        pytest.skip(missing)
    floor = Floor(grid_spec("floor", ROWS, COLS, WALL), dict(WEST))
    try:
        floor.start()
        yield floor
    finally:
        floor.stop()


def _shuttle(floor: Floor, legs: int, timeout: float) -> None:
    """Every vehicle drives `legs` routes, west to east and back, each asked for as soon
    as the vehicle has finished the one before."""
    left = dict.fromkeys(WEST, legs)
    at_west = dict.fromkeys(WEST, True)
    busy: set[str] = set()
    deadline = time.monotonic() + timeout
    while (busy or any(left.values())) and time.monotonic() < deadline:
        for agv in sorted(busy):
            if floor.done(agv):
                floor.finished.append(floor.api.get_route(floor.map_id, agv)
                                      .model_dump(mode="json"))
                busy.discard(agv)
        for agv in sorted(left):
            if agv not in busy and left[agv]:
                floor.errand(agv, EAST[agv] if at_west[agv] else WEST[agv])
                at_west[agv] = not at_west[agv]
                left[agv] -= 1
                busy.add(agv)
        time.sleep(0.1)
    assert not busy and not any(left.values()), \
        f"unfinished after {timeout} s: {sorted(busy)}, {left}\n{floor.logs()}"


def _check(floor: Floor) -> None:
    conflicts = find_conflicts(None, floor.checker_profile(), floor.checker_routes())
    assert conflicts == [], conflicts[:5]
    spacing = floor.spec["grid"]["spacing"]
    separation = floor.observer.min_separation()
    assert separation >= spacing - POSITION_TOLERANCE, separation


def test_six_vehicles_cross_and_finish_every_order(floor: Floor) -> None:
    _shuttle(floor, legs=3, timeout=120)
    assert len(floor.finished) == 18
    _check(floor)
    # Every order the bridge published was a 2.0 order of ours, every progress came from
    # the vehicles' own states (the service saw no refusal: no last_error anywhere).
    for agv in floor.api.list_agvs(floor.map_id):
        assert agv.vda5050 is not None and agv.vda5050.manufacturer == MAKER
        assert agv.connection == "ONLINE" and agv.last_error is None
    orders = [m for t, m in floor.observer.published if t.endswith("/order")]
    assert any(m["orderUpdateId"] > 0 for m in orders)  # released step by step
    # Every message on the vehicles' topics — the bridge's orders and instant actions, the
    # vehicles' states, connections and visualizations — valid by the official schemas.
    schemas = Schemas()
    kinds: dict[str, int] = {}
    for kind, message in floor.observer.everything:
        kinds[kind] = kinds.get(kind, 0) + 1
        assert schemas.errors(kind, message) == [], (kind, message)
    assert {"order", "instantActions", "state", "connection", "visualization"} <= set(kinds)
