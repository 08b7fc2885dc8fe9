"""Per-app state and the dependencies the routers share."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated

from fastapi import Depends, Path, Request

from app.api.errors import ApiProblem
from app.api.metrics import Metrics
from app.api.streams import EventStreams
from app.core import Fleet, MapRegistry
from app.core.graph import NodeId as CoreNodeId
from app.replica import ReplicaStatus, SingleInstance
from app.schemas.common import AgvId as AgvIdType
from app.settings import Settings

__all__ = [
    "AgvIdPath",
    "AppState",
    "FleetDep",
    "MapIdPath",
    "StateDep",
    "get_fleet",
    "get_state",
    "resolve_node",
]


@dataclass
class AppState:
    settings: Settings
    registry: MapRegistry
    streams: EventStreams = field(default_factory=EventStreams)
    ready: bool = True
    #: Leader or follower (one instance alone always leads).
    replica: ReplicaStatus = field(default_factory=lambda: SingleInstance(None))
    metrics: Metrics = field(init=False)

    def __post_init__(self) -> None:
        self.metrics = Metrics(self.registry.all, lambda: self.replica)


# Dependencies are `async def` on purpose: FastAPI runs a plain `def` dependency in the
# thread pool, one hop per dependency per request; these never block.
async def get_state(request: Request) -> AppState:
    state: AppState = request.app.state.agv
    return state


StateDep = Annotated[AppState, Depends(get_state)]

MapIdPath = Annotated[str, Path(description="The map's id.", examples=["paper-8x8"],
                                min_length=1, max_length=64)]
AgvIdPath = Annotated[AgvIdType, Path(description="The AGV's id.", examples=["AGV2"])]


async def get_fleet(map_id: MapIdPath, state: StateDep) -> Fleet:
    return state.registry.get(map_id)


FleetDep = Annotated[Fleet, Depends(get_fleet)]


def resolve_node(fleet: Fleet, raw: CoreNodeId) -> CoreNodeId:
    """The map's own id for a node a client names (`WarehouseMap.resolve`: exactly, else
    `"12"` ↔ `12`). Raises UnknownNode."""
    return fleet.map.resolve(raw)


def not_found(detail: str) -> ApiProblem:
    return ApiProblem("not-found", detail)
