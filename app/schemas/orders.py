"""VDA 5050 2.x: a route answered as the order (or order update) sent to its vehicle."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["NodePositionPublic", "OrderEdgePublic", "OrderNodePublic", "OrderPublic"]

POSITION_EXAMPLE: dict[str, Any] = {"x": 0.0, "y": 0.0, "theta": 0.0, "mapId": "paper-8x8"}
NODE_EXAMPLE: dict[str, Any] = {"nodeId": "1", "sequenceId": 0, "released": True,
                                "nodePosition": POSITION_EXAMPLE, "actions": []}
EDGE_EXAMPLE: dict[str, Any] = {"edgeId": "1-2", "sequenceId": 1, "released": True,
                                "startNodeId": "1", "endNodeId": "2", "maxSpeed": 1.0,
                                "length": 1.0, "actions": []}
ORDER_EXAMPLE: dict[str, Any] = {
    "headerId": 0, "timestamp": "2026-01-01T00:00:00.000Z", "version": "2.0.0",
    "manufacturer": "agv-planner", "serialNumber": "AGV2", "orderId": "AGV2-1",
    "orderUpdateId": 0,
    "nodes": [NODE_EXAMPLE,
              {"nodeId": "2", "sequenceId": 2, "released": False,
               "nodePosition": {"x": 1.0, "y": 0.0, "theta": 0.0, "mapId": "paper-8x8"},
               "actions": []}],
    "edges": [{**EDGE_EXAMPLE, "released": False}],
}


class NodePositionPublic(BaseModel):
    """Where a node is, and the heading the vehicle has there (radians, CCW from +x)."""

    model_config = ConfigDict(json_schema_extra={"examples": [POSITION_EXAMPLE]})

    x: float
    y: float
    theta: float | None = Field(
        None, description="Heading at the node, radians counter-clockwise from +x; null "
        "where any heading will do.")
    mapId: str


class OrderNodePublic(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [NODE_EXAMPLE]})

    nodeId: str
    sequenceId: int = Field(ge=0, description="2k for step k of the route (0, 2, 4, …), "
                            "the same in every update.")
    released: bool = Field(description="The vehicle may drive there (step ≤ "
                           "`released_until`).")
    nodePosition: NodePositionPublic
    actions: list[Any] = Field(default_factory=list)


class OrderEdgePublic(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [EDGE_EXAMPLE]})

    edgeId: str = Field(description="`{startNodeId}-{endNodeId}`.")
    sequenceId: int = Field(ge=1, description="2k + 1 for the edge from step k (1, 3, …).")
    released: bool = Field(description="Both its nodes are released.")
    startNodeId: str
    endNodeId: str
    maxSpeed: float = Field(description="The map's vehicle speed, m/s.")
    length: float = Field(description="Arc length, m.")
    actions: list[Any] = Field(default_factory=list)


class OrderPublic(BaseModel):
    """A VDA 5050 2.x order: the route from step 0 (update 0), or from the stitching node
    of update N (update N + 1)."""

    model_config = ConfigDict(json_schema_extra={"examples": [ORDER_EXAMPLE]})

    headerId: int = Field(ge=0)
    timestamp: str = Field(description="ISO 8601, UTC.")
    version: str = "2.0.0"
    manufacturer: str
    serialNumber: str
    orderId: str = Field(description="One per route: a new route is a new order.")
    orderUpdateId: int = Field(ge=0)
    nodes: list[OrderNodePublic]
    edges: list[OrderEdgePublic]
