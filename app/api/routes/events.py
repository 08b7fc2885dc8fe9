"""`/v1/maps/{map_id}/events`: Server-Sent Events, one per change of the map.

Ids increase per map. A new connection gets only new events; one that reconnects with
`Last-Event-ID` gets what it missed from the last 1,000 kept, or one `reset` event (refetch
the state) and then live events. A comment line keeps an idle stream alive. The stream
ends when the client goes, when the map is deleted, and when the service shuts down.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterable
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query
from fastapi.encoders import jsonable_encoder
from fastapi.sse import EventSourceResponse, ServerSentEvent

from app.api.convert import agv_public, closure_public, reservation_public, route_public
from app.api.deps import FleetDep, StateDep
from app.api.openapi import problems
from app.api.streams import EventStreams
from app.core import Fleet, IdleAgv, Route
from app.core.closures import Closure
from app.core.events import Event
from app.core.reservations import NodeWindow
from app.schemas import ResetData

router = APIRouter(tags=["events"])

RETRY_MS = 2000

_DESCRIPTION = """\
A `text/event-stream` of every change on the map, one event each:

| event | data |
|---|---|
| `route.committed`, `route.released` | the route (as `GET …/routes/{agv_id}`) |
| `progress` | `{"agv_id", "node" or "time", "released"}` |
| `hold.added`, `hold.removed` | the reservation |
| `agv.idle` | the AGV (as `GET …/agvs/{agv_id}`) |
| `agv.removed` | `{"agv_id"}` |
| `agv.connection` | `{"agv_id", "connection"}`: a bound VDA 5050 vehicle's connection state |
| `closure.added`, `closure.active`, `closure.removed` | the closure (as `GET …/closures/{id}`) |
| `reset` | `{"last_event_id", "reason"}`: events were missed and are no longer kept; \
refetch the state |

Every event has an integer `id`, increasing per map. A new connection gets only new events.
A client that reconnects with `Last-Event-ID` (browsers do so by themselves; or
`?last_event_id=`) gets every event it missed from the last 1,000 kept per map, or, if
that id is older (or unknown to this server), one `reset` and then live events. An idle
stream carries a comment line every 15 s. The stream ends when the map is deleted or the
service shuts down. Browsers' `EventSource` cannot send headers: the API key may be
given as `?access_token=`.
"""


def event_payload(fleet: Fleet, event: Event) -> str:
    data = event.data
    body: Any
    if isinstance(data, Route):
        return route_public(fleet, data).model_dump_json(by_alias=True)
    if isinstance(data, NodeWindow):
        return reservation_public(fleet, data).model_dump_json(by_alias=True)
    if isinstance(data, Closure):
        return closure_public(fleet, data).model_dump_json(by_alias=True)
    if isinstance(data, IdleAgv):
        return agv_public(fleet, data).model_dump_json(by_alias=True)
    body = jsonable_encoder(data)
    return json.dumps(body, separators=(",", ":"))


def _sse(fleet: Fleet, event: Event) -> ServerSentEvent:
    return ServerSentEvent(event=event.type, id=str(event.id),
                           raw_data=event_payload(fleet, event))


def _reset(last_id: int, reason: str) -> ServerSentEvent:
    data = ResetData(last_event_id=last_id, reason=reason)
    return ServerSentEvent(event="reset", id=str(last_id), raw_data=data.model_dump_json())


#: How long a follower waits for events a client names but it has not applied yet.
FOLLOWER_WAIT_S = 2.0


async def event_stream(fleet: Fleet, streams: EventStreams, resume: int | None,
                       keepalive: float, follower: bool = False
                       ) -> AsyncIterable[ServerSentEvent]:
    log = fleet.events
    sub = streams.subscribe(fleet.map_id, log)
    try:
        yield ServerSentEvent(comment=f"events of map {fleet.map_id}", retry=RETRY_MS)
        if follower and resume is not None:
            # A client coming from the leader may have seen events this follower has not
            # applied yet: wait a moment for them rather than answer `reset`.
            waited = 0.0
            while log.last_id < resume and waited < FOLLOWER_WAIT_S:
                await asyncio.sleep(0.05)
                waited += 0.05
        last = log.last_id
        if resume is not None:
            missed = None if resume > last else log.since(resume)
            if missed is None:
                last = log.last_id
                why = ("that event id is unknown to this server (it restarted?)"
                       if resume > last else "the events after it are no longer kept")
                yield _reset(last, f"Last-Event-ID {resume}: {why}; refetch the state")
            else:
                for event in missed:
                    yield _sse(fleet, event)
                    last = event.id
        while True:
            try:
                item = await asyncio.wait_for(sub.queue.get(), keepalive)
            except TimeoutError:
                yield ServerSentEvent(comment="keep-alive")
                continue
            if item is None:
                return
            if item.id <= last:
                continue
            if item.id == last + 1 and not sub.overflowed:
                yield _sse(fleet, item)
                last = item.id
                continue
            # A gap (this client fell behind): fill it from the log, or reset.
            sub.overflowed = False
            missed = log.since(last)
            if missed is None:
                last = log.last_id
                yield _reset(last, "this stream fell too far behind; refetch the state")
                continue
            for event in missed:
                yield _sse(fleet, event)
                last = event.id
    finally:
        streams.unsubscribe(sub)


@router.get(
    "/v1/maps/{map_id}/events",
    response_class=EventSourceResponse,
    operation_id="stream_events",
    response_description="The event stream (`text/event-stream`), until the client goes.",
    summary="Stream the map's changes (Server-Sent Events)",
    description=_DESCRIPTION,
    responses=problems(404, 422),
)
async def stream_events(
    fleet: FleetDep,
    state: StateDep,
    last_event_id: Annotated[int | None, Header(
        ge=0, le=2**53, description="The id of the last event received: resume after it."
    )] = None,
    last_event_id_query: Annotated[int | None, Query(
        alias="last_event_id", ge=0, le=2**53,
        description="As the `Last-Event-ID` header (which wins), for clients that cannot "
        "set headers."
    )] = None,
    access_token: Annotated[str | None, Query(
        max_length=512, description="The API key, for browsers' EventSource (which cannot "
        "send headers); only when the service has API keys."
    )] = None,
) -> AsyncIterable[ServerSentEvent]:
    resume = last_event_id if last_event_id is not None else last_event_id_query
    async for item in event_stream(fleet, state.streams, resume,
                                   state.settings.events_keepalive_seconds,
                                   follower=state.replica.role != "leader"):
        yield item
