"""Small helpers for the core tests: the §6 profile, a fresh fleet, plain-data views of
the core's objects for the independent checker (which never imports the planner)."""

from __future__ import annotations

import math
from typing import Any

from app.core import Fleet, HeuristicCache, PlanningBudget, Route, VehicleProfile, WarehouseMap
from app.core import grid_map as _grid_map

PAPER_PROFILE = VehicleProfile(speed=1.0, acceleration=2.0, deceleration=2.0,
                               rotation_time=1.0, clearance=0.5)
UNIT_PROFILE = VehicleProfile(speed=1.0, acceleration=None, deceleration=None,
                              rotation_time=0.0, clearance=0.5)
CACHE = HeuristicCache()


def paper_grid() -> WarehouseMap:
    return _grid_map(8, 8)


def fleet(wmap: WarehouseMap | None = None, profile: VehicleProfile = PAPER_PROFILE,
          budget: PlanningBudget | None = None) -> Fleet:
    return Fleet("test", wmap or paper_grid(), profile, CACHE, budget)


def plain_map(wmap: WarehouseMap) -> tuple[dict[Any, tuple[float, float]],
                                            dict[tuple[Any, Any], float]]:
    nodes = {nid: (wmap.xs[i], wmap.ys[i]) for i, nid in enumerate(wmap.node_ids)}
    arcs = {(wmap.node_ids[a.tail], wmap.node_ids[a.head]): a.length for a in wmap.arcs}
    return nodes, arcs


def plain_profile(profile: VehicleProfile) -> dict[str, Any]:
    return {"speed": profile.speed, "acceleration": profile.acceleration,
            "deceleration": profile.deceleration, "rotation_time": profile.rotation_time,
            "clearance": profile.clearance}


def plain_route(wmap: WarehouseMap, route: Route) -> dict[str, Any]:
    return {
        "agv_id": route.agv_id,
        "start_time": route.start_time,
        "steps": [
            {"node": wmap.node_ids[s.node], "atime": s.atime, "dtime": s.dtime,
             "tNode": s.tnode, "heading_in": s.heading_in, "heading_out": s.heading_out}
            for s in route.steps
        ],
    }


def plain_holders(fl: Fleet) -> list[dict[str, Any]]:
    """Idle and hold windows of a fleet, as the checker takes them."""
    return [
        {"holder": w.holder, "node": fl.map.node_ids[w.node], "start": w.start, "end": w.end}
        for w in fl.table.node_windows()
        if w.kind != "route"
    ]


def all_routes(fl: Fleet, history: list[Route]) -> list[dict[str, Any]]:
    return [plain_route(fl.map, r) for r in history]


INF = math.inf


def independent_check(fl: Fleet, routes: list[Route], profile: VehicleProfile | None = None
                      ) -> list[str]:
    """Kinematics of every route, then conflicts among them and the fleet's idle AGVs and
    holds, by the independent checker (tests/support/checker.py)."""
    from tests.support.checker import check_route_kinematics, find_conflicts

    graph = plain_map(fl.map)
    prof = plain_profile(profile or fl.profile)
    problems: list[str] = []
    for r in routes:
        problems += check_route_kinematics(graph, prof, plain_route(fl.map, r))
    problems += find_conflicts(graph, prof, [plain_route(fl.map, r) for r in routes],
                               plain_holders(fl))
    return problems
