"""`/v1/maps/{map_id}/clock`: the map's clock, moved only by reports and heartbeats."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import FleetDep
from app.api.openapi import problems
from app.schemas import ClockCreate, ClockPublic

router = APIRouter(prefix="/v1/maps/{map_id}/clock", tags=["execution"])


def _clock(fleet: FleetDep) -> ClockPublic:
    t = fleet.map_time
    return ClockPublic(map_id=fleet.map_id, time=None if t == float("-inf") else t)


@router.get(
    "",
    operation_id="get_clock",
    response_description="The map's clock.",
    summary="Read the map's clock",
    description="The latest time a report or heartbeat carried (null before the first). "
    "It never runs by itself and never goes back; holds and idle windows are passed once "
    "their end lies behind it.",
    responses=problems(404, 422),
)
def get_clock(fleet: FleetDep) -> ClockPublic:
    return _clock(fleet)


@router.post(
    "",
    operation_id="advance_clock",
    response_description="The map's clock now.",
    summary="Send a clock heartbeat",
    description="A fleet controller's heartbeat while nothing else happens: the map's clock "
    "moves to `time` (an earlier time changes nothing). Holds and idle windows whose end it "
    "passes stop holding up the steps after them, which may then be released.",
    responses=problems(404, 422),
)
def advance_clock(body: ClockCreate, fleet: FleetDep) -> ClockPublic:
    fleet.advance_clock(body.time)
    return _clock(fleet)
