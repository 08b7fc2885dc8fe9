"""Maps: a grid (the paper's Fig. 1), a general graph, or a MovingAI `.map`, with the
vehicle profile its AGVs share."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from app.schemas.common import MapId, NodeId

__all__ = [
    "ArcCreate",
    "ArcPublic",
    "GridCreate",
    "MapCreate",
    "MapList",
    "MapPublic",
    "MovingAICreate",
    "NodeCreate",
    "NodePublic",
    "VehicleCreate",
    "VehiclePublic",
]

Execution = Literal["timetable", "confirmed"]
IdleAgvs = Literal["hold", "make_way"]
Coordinate = Annotated[float, Field(ge=-1e9, le=1e9, allow_inf_nan=False)]
GridNode = Annotated[StrictInt, Field(ge=1)]
GridPair = tuple[GridNode, GridNode]

PAPER_GRID_EXAMPLE: dict[str, Any] = {
    "id": "hall-a",
    "grid": {"rows": 8, "cols": 8, "spacing": 1.0, "blocked_nodes": [20],
             "blocked_arcs": [[3, 4]], "one_way_arcs": [[9, 10]]},
    "vehicle": {"speed": 1.0, "acceleration": 2.0, "deceleration": 2.0,
                "rotation_time": 1.0, "clearance": 0.5},
}
LIF_EXAMPLE: dict[str, Any] = {
    "id": "hall-lif",
    "lif": {
        "metaInformation": {"projectIdentification": "hall", "creator": "cad",
                            "exportTimestamp": "2026-01-01T00:00:00Z", "lifVersion": "1.0.0"},
        "layouts": [{
            "layoutId": "L1", "layoutName": "ground floor", "layoutVersion": "1",
            "nodes": [{"nodeId": "A", "nodePosition": {"x": 0.0, "y": 0.0}},
                      {"nodeId": "B", "nodePosition": {"x": 2.0, "y": 0.0}},
                      {"nodeId": "C", "nodePosition": {"x": 2.0, "y": 1.5}}],
            "edges": [
                {"edgeId": "AB", "startNodeId": "A", "endNodeId": "B",
                 "vehicleTypeEdgeProperties": [{"vehicleTypeId": "tugger"}]},
                {"edgeId": "BA", "startNodeId": "B", "endNodeId": "A",
                 "vehicleTypeEdgeProperties": [{"vehicleTypeId": "tugger"}]},
                {"edgeId": "BC", "startNodeId": "B", "endNodeId": "C",
                 "vehicleTypeEdgeProperties": [{"vehicleTypeId": "tugger"}]}],
            "stations": [{"stationId": "S1", "interactionNodeIds": ["C"],
                          "stationPosition": {"x": 2.0, "y": 1.5}}],
        }],
    },
    "layout_id": "L1",
    "vehicle_type_id": "tugger",
}

GRAPH_EXAMPLE: dict[str, Any] = {
    "id": "dock",
    "nodes": [{"id": "A", "x": 0.0, "y": 0.0}, {"id": "B", "x": 2.0, "y": 0.0},
              {"id": "C", "x": 2.0, "y": 2.0}],
    "arcs": [{"from": "A", "to": "B", "length": 2.5},
             {"from": "B", "to": "C", "two_way": False}],
}


class _Input(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_by_name=True, validate_by_alias=True)


class GridCreate(_Input):
    """`rows × cols` nodes numbered 1 … rows·cols row-major from the top-left (north is
    row 0), 4-connected, `spacing` metres apart."""

    model_config = ConfigDict(json_schema_extra={"examples": [PAPER_GRID_EXAMPLE["grid"]]})

    rows: int = Field(ge=1, le=10_000)
    cols: int = Field(ge=1, le=10_000)
    spacing: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False, description="Metres.")
    blocked_nodes: list[GridNode] = Field(default_factory=list, max_length=4_000_000,
                                          description="Nodes that are not there (racks).")
    blocked_arcs: list[GridPair] = Field(
        default_factory=list, description="Neighbour pairs whose connection is removed, "
        "both directions.")
    one_way_arcs: list[GridPair] = Field(
        default_factory=list, description="`[a, b]`: only `a → b` remains.")


class NodeCreate(_Input):
    id: NodeId
    x: Coordinate = Field(description="Metres, east.")
    y: Coordinate = Field(description="Metres, north.")


class ArcCreate(_Input):
    from_: NodeId = Field(alias="from")
    to: NodeId
    length: float | None = Field(
        None, gt=0, le=1e9, allow_inf_nan=False,
        description="Metres; default the distance of the end nodes, never shorter.")
    two_way: bool = Field(True, description="Also the arc back, on the same lane.")


class MovingAICreate(_Input):
    """A MovingAI benchmark `.map` (`type`, `height`, `width`, `map`, then the rows; `.`
    is free): cell (x, y) becomes grid node `y·width + x + 1`."""

    text: str = Field(min_length=1, max_length=8 * 2**20)
    spacing: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False)


class VehicleCreate(_Input):
    """The profile every AGV on the map shares (planning model §2)."""

    model_config = ConfigDict(json_schema_extra={"examples": [PAPER_GRID_EXAMPLE["vehicle"]]})

    speed: float = Field(1.0, ge=1e-3, le=100.0, allow_inf_nan=False,
                         description="Cruise speed v, m/s.")
    acceleration: float | None = Field(2.0, ge=1e-3, le=1000.0, allow_inf_nan=False,
                                       description="a, m/s²; null: instantaneous.")
    deceleration: float | None = Field(2.0, ge=1e-3, le=1000.0, allow_inf_nan=False,
                                       description="d, m/s²; null: instantaneous.")
    rotation_time: float = Field(1.0, ge=0.0, le=3600.0, allow_inf_nan=False,
                                 description="Seconds per 90° of rotation; 0: free.")
    clearance: float = Field(0.5, gt=0.0, le=3600.0, allow_inf_nan=False,
                             description="Seconds a node is held before arrival and after "
                             "departure; at least v/(2a).")
    length: float | None = Field(
        None, ge=0.0, le=1e6, allow_inf_nan=False,
        description="The vehicle's body length, m (confirmed maps: a report at a node this "
        "far on proves it has left the last one). Null: 2·speed·clearance.")


class MapCreate(_Input):
    """Exactly one of `grid`, `nodes` (+ `arcs`), `movingai` or `lif`."""

    model_config = ConfigDict(json_schema_extra={"examples": [PAPER_GRID_EXAMPLE,
                                                              GRAPH_EXAMPLE, LIF_EXAMPLE]})

    id: MapId | None = Field(None, description="Optional; the server makes one (`map-N`).")
    grid: GridCreate | None = None
    nodes: list[NodeCreate] | None = Field(None, min_length=1)
    arcs: list[ArcCreate] | None = None
    movingai: MovingAICreate | None = None
    lif: dict[str, Any] | None = Field(
        None, description="A VDA LIF 1.x document (Layout Interchange Format): the layout "
        "`layout_id` (optional when it has one) for vehicle type `vehicle_type_id` becomes "
        "a graph map: `nodes[].nodePosition`, `edges[].startNodeId/endNodeId` (an edge and "
        "its reverse: one two-way lane; lengths from the node positions), edges and nodes "
        "whose `vehicleType…Properties` name other types only left out, `stations[]"
        ".interactionNodeIds` added to `stations`.")
    layout_id: str | None = Field(None, max_length=256, description="With `lif`.")
    vehicle_type_id: str | None = Field(None, max_length=256, description="With `lif`.")
    vehicle: VehicleCreate | None = Field(None, description="Default: the paper's profile.")
    execution: Execution = Field(
        "timetable", description="`timetable` (default): §4 windows, for fleets that drive "
        "by the clock; `confirmed`: windows from the moment a vehicle can no longer stop "
        "short of a node until a report proves it has left it, safe and deadlock-free "
        "whatever the delays (planning-model §7).")
    release_horizon: int = Field(
        3, ge=1, le=10_000, description="Steps beyond an AGV's last reported one that may be "
        "released to it (stretched as far as it needs to stop in time).")
    stations: list[NodeId] = Field(
        default_factory=list, max_length=10_000, description="Nodes that are often goals "
        "(pick stations, chargers, parking): their exact heuristic tables are built at "
        "registration and kept, so the first route to each is as fast as the next. Costs "
        "registration time and memory (`422` when they would not fit in "
        "AGV_HEURISTIC_CACHE_MB).", examples=[[12, 57]])
    idle_agvs: IdleAgvs = Field(
        "hold", description="`hold` (default): an idle AGV holds its node for good. "
        "`make_way`: a movable idle AGV (`movable: true`) on a requested route's goal or in "
        "its way is given a route of its own to a nearby free node (a make-way route), "
        "planned and committed with the request, all or nothing, when that makes the "
        "request arrive earlier (or at all).")
    no_parking: list[NodeId] = Field(
        default_factory=list, max_length=100_000, description="Nodes no make-way route may "
        "end at (aisles, crossings, chargers kept free).")
    make_way_depth: int = Field(
        3, ge=0, le=64, description="At most this many AGVs are moved for one request "
        "(moving one may need moving another).")
    make_way_timeout: float = Field(
        30.0, gt=0, le=86_400, description="Confirmed maps: seconds of the map's clock a "
        "make-way route may go without a report after its step 1 is released.")

    @model_validator(mode="after")
    def _one_layout(self) -> MapCreate:
        given = [name for name in ("grid", "nodes", "movingai", "lif")
                 if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of 'grid', 'nodes' (with 'arcs'), 'movingai' "
                             f"or 'lif'; got {', '.join(given) or 'none'}")
        if self.arcs is not None and self.nodes is None:
            raise ValueError("'arcs' goes with 'nodes'")
        if self.lif is None and (self.layout_id or self.vehicle_type_id):
            raise ValueError("'layout_id' and 'vehicle_type_id' go with 'lif'")
        return self


class VehiclePublic(BaseModel):
    speed: float
    acceleration: float | None
    deceleration: float | None
    rotation_time: float
    clearance: float
    length: float = Field(description="Body length, m (2·speed·clearance unless given).")


class NodePublic(BaseModel):
    id: NodeId
    x: float
    y: float


class ArcPublic(BaseModel):
    """One lane: both directions (`two_way`) or only `from → to`."""

    model_config = ConfigDict(validate_by_name=True, validate_by_alias=True)

    from_: NodeId = Field(alias="from")
    to: NodeId
    length: float
    two_way: bool


class MapPublic(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"id": "paper-8x8", "kind": "grid", "node_count": 64, "arc_count": 224,
                 "rows": 8, "cols": 8, "spacing": 1.0,
                 "vehicle": {**PAPER_GRID_EXAMPLE["vehicle"], "length": 1.0},
                 "execution": "timetable", "release_horizon": 3, "clock": None,
                 "stations": [], "idle_agvs": "hold", "no_parking": [],
                 "make_way_depth": 3, "make_way_timeout": 30.0, "agv_count": 0,
                 "route_count": 0, "nodes": None, "arcs": None, "blocked_nodes": None}
            ]
        }
    )

    id: str
    kind: Literal["grid", "graph"]
    node_count: int
    arc_count: int = Field(description="Directed arcs (a two-way lane counts twice).")
    rows: int | None = Field(None, description="Grids only.")
    cols: int | None = Field(None, description="Grids only.")
    spacing: float | None = Field(None, description="Grids only: metres between nodes.")
    vehicle: VehiclePublic
    execution: Execution = "timetable"
    release_horizon: int = 3
    clock: float | None = Field(None, description="The map's clock: the latest time a "
                                "report or heartbeat carried; null before the first.")
    stations: list[NodeId] = Field(
        default_factory=list, description="The declared stations (their tables are warm).")
    idle_agvs: IdleAgvs = "hold"
    no_parking: list[NodeId] = Field(default_factory=list)
    make_way_depth: int = 3
    make_way_timeout: float = 30.0
    agv_count: int = Field(description="AGVs with a route or standing idle.")
    route_count: int
    nodes: list[NodePublic] | None = Field(None, description="With `?include=geometry`.")
    arcs: list[ArcPublic] | None = Field(None, description="With `?include=geometry`.")
    blocked_nodes: list[int] | None = Field(
        None, description="With `?include=geometry`, grids: the node numbers that are not "
        "there.")


class MapList(BaseModel):
    items: list[MapPublic]
