"""`/v1/maps`: register, list, read and delete maps."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response, status

from app.api.convert import map_public
from app.api.deps import FleetDep, MapIdPath, StateDep
from app.api.errors import ApiProblem
from app.api.openapi import problems
from app.core import (
    ArcSpec,
    MakeWayPolicy,
    NodeSpec,
    VehicleProfile,
    WarehouseMap,
    grid_map,
    parse_movingai,
)
from app.core.execution import ExecutionModel
from app.core.graph import NodeId
from app.core.lif import parse_lif
from app.schemas import MapCreate, MapList, MapPublic

router = APIRouter(prefix="/v1/maps", tags=["maps"])


def _movingai_cells(text: str) -> int:
    header: dict[str, str] = {}
    for line in text.splitlines()[:16]:
        parts = line.split()
        if parts and parts[0].lower() == "map":
            break
        if len(parts) >= 2:
            header[parts[0].lower()] = parts[1]
    try:
        return int(header["height"]) * int(header["width"])
    except (KeyError, ValueError):
        return 0  # the parser says what is missing


def _too_large(count: int, max_nodes: int, what: str) -> ApiProblem:
    return ApiProblem("map-too-large", f"the map has {count} {what}; this service takes at "
                      f"most {max_nodes} nodes per map (AGV_MAX_NODES)",
                      limit=max_nodes, node_count=count)


def build_map(body: MapCreate, max_nodes: int) -> tuple[WarehouseMap, list[NodeId]]:
    """The core map for a request and the stations its layout declares; raises InvalidMap
    or map-too-large."""
    if body.lif is not None:
        layout = parse_lif(body.lif, body.layout_id, body.vehicle_type_id)
        if len(layout.nodes) > max_nodes:
            raise _too_large(len(layout.nodes), max_nodes, "nodes")
        return WarehouseMap.from_specs(layout.nodes, layout.arcs), list(layout.stations)
    if body.grid is not None:
        g = body.grid
        if g.rows * g.cols > max_nodes:
            raise _too_large(g.rows * g.cols, max_nodes, f"cells ({g.rows} × {g.cols})")
        return grid_map(g.rows, g.cols, g.spacing, g.blocked_nodes, g.blocked_arcs,
                        g.one_way_arcs), []
    if body.nodes is not None:
        if len(body.nodes) > max_nodes:
            raise _too_large(len(body.nodes), max_nodes, "nodes")
        return WarehouseMap.from_specs(
            [NodeSpec(n.id, n.x, n.y) for n in body.nodes],
            [ArcSpec(a.from_, a.to, a.length, a.two_way) for a in body.arcs or ()],
        ), []
    assert body.movingai is not None
    cells = _movingai_cells(body.movingai.text)
    if cells > max_nodes:
        raise _too_large(cells, max_nodes, "cells")
    return parse_movingai(body.movingai.text, body.movingai.spacing), []


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    operation_id="create_map",
    response_description="Created: the map (`Location` names it).",
    summary="Register a map",
    description="A grid (`grid`: the paper's Fig. 1 numbering, blocked nodes, blocked and "
    "one-way arcs), a general graph (`nodes` and `arcs`), a MovingAI `.map` "
    "(`movingai`), or a VDA LIF layout (`lif`, `layout_id`, `vehicle_type_id`), with the "
    "vehicle profile its AGVs share (default: the paper's). "
    "`201` with the map and `Location: /v1/maps/{id}`. `stations` (optional): nodes that "
    "are often goals, their exact heuristic tables built now and kept warm. A map over the "
    "size limit is `422 /problems/map-too-large`; too many maps "
    "`409 /problems/limit-reached`; an id in use `409 /problems/conflict`.",
    responses=problems(409, 422, d422="`/problems/validation-error` (with `errors`), "
                       "`/problems/invalid-map` (an inconsistent map: `detail` names the "
                       "problem), `/problems/map-too-large` (over AGV_MAX_NODES), "
                       "`/problems/invalid-vehicle` (a profile that breaks the model: "
                       "`detail` says what works)."),
)
def create_map(body: MapCreate, state: StateDep, response: Response) -> MapPublic:
    wmap, declared = build_map(body, state.settings.max_nodes)
    vehicle = body.vehicle.model_dump() if body.vehicle else {}
    length = vehicle.pop("length", None)
    profile = VehicleProfile(**vehicle)
    execution = ExecutionModel.build(body.execution, profile, length, body.release_horizon)
    stations = [wmap.index(wmap.resolve(n)) for n in [*body.stations, *declared]]
    make_way = MakeWayPolicy(body.idle_agvs,
                             frozenset(wmap.index(wmap.resolve(n)) for n in body.no_parking),
                             body.make_way_depth, body.make_way_timeout)
    fleet = state.registry.add(wmap, profile, body.id, execution, stations, make_way)
    response.headers["Location"] = f"/v1/maps/{fleet.map_id}"
    return map_public(fleet)


@router.get(
    "",
    operation_id="list_maps",
    response_description="The maps.",
    summary="List the maps",
    description="Every map the service holds, as `{\"items\": [...]}`, without geometry.",
)
def list_maps(state: StateDep) -> MapList:
    return MapList(items=[map_public(f) for f in state.registry.all()])


@router.get(
    "/{map_id}",
    operation_id="get_map",
    response_description="The map.",
    summary="Read a map",
    description="The map resource. With `?include=geometry` also every node with its "
    "coordinates, every lane (`two_way` or one-way `from → to`) and, on a grid, the "
    "blocked node numbers: what a client needs to draw it.",
    responses=problems(404, 422),
)
def get_map(
    fleet: FleetDep,
    include: Annotated[Literal["geometry"] | None,
                       Query(description="`geometry`: add nodes, arcs, blocked nodes.")] = None,
) -> MapPublic:
    return map_public(fleet, geometry=include == "geometry")


@router.delete(
    "/{map_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    operation_id="delete_map",
    response_description="Deleted.",
    summary="Delete a map",
    description="Forgets the map with all its routes, AGVs and windows; its event "
    "streams end.",
    responses=problems(404, 422),
)
def delete_map(map_id: MapIdPath, state: StateDep) -> Response:
    state.registry.remove(map_id)
    state.streams.close_map(map_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
