"""A typed Python client for the v1 API, for integrators (and the service's own end-to-end
tests and benchmarks): `AgvClient` (sync) and `AsyncAgvClient` (async), one method per
operation, results as the API's own pydantic schemas, errors as `ApiError` carrying the
problem+json.

    from app.client import AgvClient, ApiError

    with AgvClient("http://127.0.0.1:8000", api_key=None) as agv:
        route = agv.plan_route("paper-8x8", "AGV2", start=1, goal=8, start_time=0.0,
                               start_heading="E")
        print(route.arrival_time)               # 7.5
        try:
            agv.plan_route("paper-8x8", "AGV3", start=1, goal=8, start_time=0.0)
        except ApiError as e:
            print(e.status, e.type, e.detail)   # 409 /problems/no-route ...
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar
from urllib.parse import quote

import httpx
from pydantic import BaseModel

from app.client_failover import Attempts, Targets, split_urls
from app.schemas import (
    AgvList,
    AgvPublic,
    ClockPublic,
    ClosureCreate,
    ClosureList,
    ClosurePublic,
    HealthPublic,
    MapCreate,
    MapList,
    MapPublic,
    OrderPublic,
    Problem,
    ProgressPublic,
    ReadyPublic,
    ReservationList,
    ReservationPublic,
    RouteBatchCreate,
    RouteBatchPublic,
    RouteCommitted,
    RouteList,
    RoutePublic,
    VehicleCreate,
)

__all__ = [
    "UNSET",
    "AgvClient",
    "ApiError",
    "AsyncAgvClient",
    "ServerEvent",
]

NodeId = int | str
Heading = str | float
Model = TypeVar("Model", bound=BaseModel)


class _Unset:
    def __repr__(self) -> str:
        return "UNSET"


#: "Not given" for `start_heading` (a re-planned AGV then keeps its arrival heading).
UNSET: Any = _Unset()


class ApiError(Exception):
    """A non-2xx answer: `status`, and the RFC 9457 `problem` (type, title, detail, and
    `errors` for validation errors; extension members are in `problem.model_extra`)."""

    def __init__(self, status: int, problem: Problem, headers: Mapping[str, str]) -> None:
        super().__init__(f"{status} {problem.title}: {problem.detail}")
        self.status = status
        self.problem = problem
        self.headers = dict(headers)

    @property
    def type(self) -> str:
        return self.problem.type

    @property
    def kind(self) -> str:
        """The last part of the type: `no-route`, `limit-reached`, ..."""
        return self.problem.type.rstrip("/").rsplit("/", 1)[-1]

    @property
    def detail(self) -> str:
        return self.problem.detail

    @property
    def errors(self) -> list[dict[str, Any]]:
        extra = self.problem.model_extra or {}
        found = extra.get("errors", [])
        return list(found) if isinstance(found, list) else []


@dataclass(frozen=True, slots=True)
class ServerEvent:
    """One Server-Sent Event of a map: `type` (`route.committed`, ..., `reset`), its
    integer `id` and its JSON `data`."""

    id: int | None
    type: str
    data: Any = field(default=None)


@dataclass(frozen=True, slots=True)
class _Call:
    method: str
    path: str
    params: dict[str, Any] | None = None
    body: Any = None
    ok: tuple[int, ...] = (200,)


def _seg(value: str) -> str:
    return quote(str(value), safe="")


def _drop_none(values: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in values.items() if v is not None}


def _problem(response: httpx.Response) -> ApiError:
    try:
        body = response.json()
        problem = Problem.model_validate(body)
    except (ValueError, TypeError):
        problem = Problem(type="about:blank", title=response.reason_phrase or "error",
                          status=response.status_code,
                          detail=response.text[:500] or response.reason_phrase)
    return ApiError(response.status_code, problem, response.headers)


def _check(call: _Call, response: httpx.Response) -> httpx.Response:
    if response.status_code not in call.ok:
        raise _problem(response)
    return response


# -- the operations, once: method, path, parameters -------------------------------------------
def _create_map(body: MapCreate | Mapping[str, Any]) -> _Call:
    data = (body.model_dump(mode="json", by_alias=True, exclude_none=True)
            if isinstance(body, MapCreate) else dict(body))
    return _Call("POST", "/v1/maps", body=data, ok=(201,))


def _get_map(map_id: str, geometry: bool) -> _Call:
    return _Call("GET", f"/v1/maps/{_seg(map_id)}",
                 params={"include": "geometry"} if geometry else None)


def _plan_route(map_id: str, agv_id: str, start: NodeId | None, goal: NodeId,
                start_time: float | None, start_heading: Heading | _Unset | None,
                algorithm: str, heuristic: str, dry_run: bool, replan: bool = False,
                vehicle: VehicleCreate | Mapping[str, Any] | None = None) -> _Call:
    body: dict[str, Any] = {"agv_id": agv_id, "goal": goal, "algorithm": algorithm,
                            "heuristic": heuristic, "dry_run": dry_run}
    if start is not None:  # absent: where the (known) AGV stands
        body["start"] = start
    if replan:
        body["replan"] = True
    if vehicle is not None:
        body["vehicle"] = _body(vehicle)
    if start_time is not None:
        body["start_time"] = start_time
    if not isinstance(start_heading, _Unset):
        body["start_heading"] = start_heading
    return _Call("POST", f"/v1/maps/{_seg(map_id)}/routes", body=body,
                 ok=(200,) if dry_run else (201,))


def _body(body: BaseModel | Mapping[str, Any]) -> dict[str, Any]:
    return (body.model_dump(mode="json", by_alias=True, exclude_unset=True)
            if isinstance(body, BaseModel) else dict(body))


def _plan_batch(map_id: str, body: RouteBatchCreate | Mapping[str, Any]) -> _Call:
    data = _body(body)
    return _Call("POST", f"/v1/maps/{_seg(map_id)}/route-batches", body=data,
                 ok=(200,) if data.get("dry_run") else (201,))


def _closure(map_id: str, closure_id: str | None = None, method: str = "GET",
             body: ClosureCreate | Mapping[str, Any] | None = None) -> _Call:
    path = f"/v1/maps/{_seg(map_id)}/closures"
    if closure_id is not None:
        path += f"/{_seg(closure_id)}"
    ok = {"GET": (200,), "POST": (201,), "DELETE": (204,)}[method]
    return _Call(method, path, body=None if body is None else _body(body), ok=ok)


def _reservations(map_id: str, node: NodeId | None, agv_id: str | None,
                  start: float | None, end: float | None) -> _Call:
    params = _drop_none({"node": None if node is None else str(node), "agv_id": agv_id,
                         "start": start, "end": end})
    return _Call("GET", f"/v1/maps/{_seg(map_id)}/reservations", params=params or None)


def _hold(map_id: str, agv_id: str, node: NodeId, start: float | None,
          end: float | None) -> _Call:
    body: dict[str, Any] = {"agv_id": agv_id, "node": node, "end": end}
    if start is not None:
        body["start"] = start
    return _Call("POST", f"/v1/maps/{_seg(map_id)}/reservations", body=body, ok=(201,))


def _progress(map_id: str, agv_id: str, node: NodeId | None, time: float | None,
              step: int | None = None, heading: float | None = None) -> _Call:
    body = _drop_none({"node": node, "time": time, "step": step, "heading": heading})
    return _Call("POST", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}/progress", body=body)


def _delay(map_id: str, agv_id: str, until: float | None, node: NodeId | None) -> _Call:
    body: dict[str, Any] = {"until": until}  # null is meant: a breakdown
    if node is not None:
        body["node"] = node
    return _Call("POST", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}/delay", body=body)


def _clock(map_id: str, time: float | None = None) -> _Call:
    path = f"/v1/maps/{_seg(map_id)}/clock"
    return _Call("GET", path) if time is None else _Call("POST", path, body={"time": time})


def _order(map_id: str, agv_id: str, after_update: int | None) -> _Call:
    return _Call("GET", f"/v1/maps/{_seg(map_id)}/routes/{_seg(agv_id)}/order",
                 params=_drop_none({"after_update": after_update}) or None, ok=(200, 204))


def _idle(map_id: str, agv_id: str, node: NodeId, heading: Heading | None,
          since: float | None, vehicle: VehicleCreate | Mapping[str, Any] | None = None,
          movable: bool | None = None) -> _Call:
    body: dict[str, Any] = {"node": node, "heading": heading, "since": since}
    if vehicle is not None:
        body["vehicle"] = _body(vehicle)
    if movable is not None:
        body["movable"] = movable
    return _Call("PUT", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}", body=body)


def _update_agv(map_id: str, agv_id: str, movable: bool | None,
                **given: Any) -> _Call:
    """PATCH: `movable` when not None; `vda5050`, `connection`, `last_error` when given
    (their None is sent: it unbinds, or clears)."""
    body = _drop_none({"movable": movable})
    for name, value in given.items():
        if not isinstance(value, _Unset):
            body[name] = value
    return _Call("PATCH", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}", body=body)


def _events(map_id: str, last_event_id: int | None) -> tuple[str, dict[str, str]]:
    headers = {"Accept": "text/event-stream"}
    if last_event_id is not None:
        headers["Last-Event-ID"] = str(last_event_id)
    return f"/v1/maps/{_seg(map_id)}/events", headers


class _SseParser:
    """The text/event-stream wire format, line by line."""

    def __init__(self) -> None:
        self._reset()

    def _reset(self) -> None:
        self.event = "message"
        self.data: list[str] = []
        self.id: str | None = None

    def feed(self, line: str) -> ServerEvent | None:
        if line == "":
            if not self.data and self.id is None:
                self._reset()
                return None
            text = "\n".join(self.data)
            try:
                data: Any = json.loads(text) if text else None
            except ValueError:
                data = text
            event = ServerEvent(int(self.id) if self.id and self.id.isdigit() else None,
                                self.event, data)
            self._reset()
            return event
        if line.startswith(":"):
            return None
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "event":
            self.event = value
        elif name == "data":
            self.data.append(value)
        elif name == "id":
            self.id = value
        return None


def _headers(api_key: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {api_key}"} if api_key else {}


class AgvClient:
    """Sync client. `AgvClient(base_url, api_key=...)`, or wrap an existing `httpx.Client`
    (e.g. FastAPI's TestClient) with `AgvClient(http=client)`.

    Several instances on one database: `base_url` may list them (a sequence, or
    comma-separated). A follower's `307` is followed to the leader; a lost connection or a
    `503` is tried again on the next instance for up to `retry_for` seconds, a write with
    the same `Idempotency-Key` every time (app/client_failover.py): done exactly once."""

    def __init__(self, base_url: str | Sequence[str] = "http://127.0.0.1:8000",
                 api_key: str | None = None, timeout: float = 30.0,
                 http: httpx.Client | None = None, retry_for: float | None = None) -> None:
        self._own = http is None
        self.targets = Targets([""] if http is not None else split_urls(base_url))
        # Retries by default only with URLs of our own (a wrapped TestClient answers as is).
        self.retry_for = retry_for if retry_for is not None else (0.0 if http else 15.0)
        self.http = http or httpx.Client(base_url=self.targets.base(), timeout=timeout)
        self.http.headers.update(_headers(api_key))

    def __enter__(self) -> AgvClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._own:
            self.http.close()

    def _send(self, call: _Call) -> httpx.Response:
        tries = Attempts(self.targets, call.method, call.path, self.retry_for)
        while True:
            try:
                response = self.http.request(
                    call.method, tries.url(), params=call.params if tries.with_params()
                    else None, json=call.body, headers=tries.headers())
            except httpx.TransportError:
                pause = tries.lost()
                if pause is None:
                    raise
                time.sleep(pause)
                continue
            pause = tries.answered(response)
            if pause is None:
                return _check(call, response)
            time.sleep(pause)

    def _get(self, call: _Call, model: type[Model]) -> Model:
        return model.model_validate_json(self._send(call).content)

    # operations
    def healthz(self) -> HealthPublic:
        return self._get(_Call("GET", "/healthz"), HealthPublic)

    def readyz(self) -> ReadyPublic:
        return self._get(_Call("GET", "/readyz"), ReadyPublic)

    def list_maps(self) -> list[MapPublic]:
        return self._get(_Call("GET", "/v1/maps"), MapList).items

    def create_map(self, body: MapCreate | Mapping[str, Any]) -> MapPublic:
        return self._get(_create_map(body), MapPublic)

    def get_map(self, map_id: str, geometry: bool = False) -> MapPublic:
        return self._get(_get_map(map_id, geometry), MapPublic)

    def delete_map(self, map_id: str) -> None:
        self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}", ok=(204,)))

    def plan_route(self, map_id: str, agv_id: str, start: NodeId | None, goal: NodeId,
                   start_time: float | None = None,
                   start_heading: Heading | _Unset | None = UNSET,
                   algorithm: Literal["sipp", "paper"] = "sipp",
                   heuristic: Literal["exact", "paper", "manhattan", "euclidean"] = "exact",
                   dry_run: bool = False, replan: bool = False,
                   vehicle: VehicleCreate | Mapping[str, Any] | None = None
                   ) -> RouteCommitted:
        """The route, and (`made_way`) the idle AGVs' routes moved out of its way; `start`
        None: where the known AGV stands."""
        return self._get(_plan_route(map_id, agv_id, start, goal, start_time, start_heading,
                                     algorithm, heuristic, dry_run, replan, vehicle),
                         RouteCommitted)

    def plan_route_batch(self, map_id: str, body: RouteBatchCreate | Mapping[str, Any]
                         ) -> RouteBatchPublic:
        """All the batch's routes or none (`dry_run` in the body: plan only)."""
        return self._get(_plan_batch(map_id, body), RouteBatchPublic)

    def list_routes(self, map_id: str) -> list[RoutePublic]:
        return self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/routes"), RouteList).items

    def create_closure(self, map_id: str, body: ClosureCreate | Mapping[str, Any]
                       ) -> ClosurePublic:
        return self._get(_closure(map_id, method="POST", body=body), ClosurePublic)

    def list_closures(self, map_id: str) -> list[ClosurePublic]:
        return self._get(_closure(map_id), ClosureList).items

    def get_closure(self, map_id: str, closure_id: str) -> ClosurePublic:
        return self._get(_closure(map_id, closure_id), ClosurePublic)

    def delete_closure(self, map_id: str, closure_id: str) -> None:
        self._send(_closure(map_id, closure_id, "DELETE"))

    def get_route(self, map_id: str, agv_id: str) -> RoutePublic:
        return self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/routes/{_seg(agv_id)}"),
                         RoutePublic)

    def release_route(self, map_id: str, agv_id: str, stop_now: bool = False) -> None:
        """DELETE the route (`stop_now`: `?stop=now`, cancelOrder to a bound vehicle)."""
        self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/routes/{_seg(agv_id)}",
                         params={"stop": "now"} if stop_now else None, ok=(204,)))

    def list_reservations(self, map_id: str, node: NodeId | None = None,
                          agv_id: str | None = None, start: float | None = None,
                          end: float | None = None) -> list[ReservationPublic]:
        return self._get(_reservations(map_id, node, agv_id, start, end),
                         ReservationList).items

    def get_reservation(self, map_id: str, reservation_id: str) -> ReservationPublic:
        return self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/reservations/"
                               f"{_seg(reservation_id)}"), ReservationPublic)

    def create_hold(self, map_id: str, agv_id: str, node: NodeId,
                    start: float | None = None, end: float | None = None
                    ) -> ReservationPublic:
        return self._get(_hold(map_id, agv_id, node, start, end), ReservationPublic)

    def delete_hold(self, map_id: str, reservation_id: str) -> None:
        self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/reservations/"
                         f"{_seg(reservation_id)}", ok=(204,)))

    def list_agvs(self, map_id: str) -> list[AgvPublic]:
        return self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/agvs"), AgvList).items

    def get_agv(self, map_id: str, agv_id: str) -> AgvPublic:
        return self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}"),
                         AgvPublic)

    def set_agv_idle(self, map_id: str, agv_id: str, node: NodeId,
                     heading: Heading | None = None, since: float | None = None,
                     vehicle: VehicleCreate | Mapping[str, Any] | None = None,
                     movable: bool | None = None) -> AgvPublic:
        return self._get(_idle(map_id, agv_id, node, heading, since, vehicle, movable),
                         AgvPublic)

    def update_agv(self, map_id: str, agv_id: str, movable: bool | None = None,
                   vda5050: Mapping[str, str] | _Unset | None = UNSET,
                   connection: str | _Unset | None = UNSET,
                   last_error: str | _Unset | None = UNSET) -> AgvPublic:
        """PATCH: the AGV's attributes (`movable` None, the others UNSET: unchanged)."""
        return self._get(_update_agv(map_id, agv_id, movable, vda5050=vda5050,
                                     connection=connection, last_error=last_error),
                         AgvPublic)

    def remove_agv(self, map_id: str, agv_id: str) -> None:
        self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}",
                         ok=(204,)))

    def report_progress(self, map_id: str, agv_id: str, node: NodeId | None = None,
                        time: float | None = None, step: int | None = None,
                        heading: float | None = None) -> ProgressPublic:
        """`heading`: radians, as a VDA 5050 vehicle reports it (its next order's first
        theta)."""
        return self._get(_progress(map_id, agv_id, node, time, step, heading),
                         ProgressPublic)

    def report_delay(self, map_id: str, agv_id: str, until: float | None,
                     node: NodeId | None = None) -> ProgressPublic:
        """The AGV cannot leave before `until` (None: it broke down)."""
        return self._get(_delay(map_id, agv_id, until, node), ProgressPublic)

    def get_clock(self, map_id: str) -> ClockPublic:
        return self._get(_clock(map_id), ClockPublic)

    def advance_clock(self, map_id: str, time: float) -> ClockPublic:
        return self._get(_clock(map_id, time), ClockPublic)

    def get_route_order(self, map_id: str, agv_id: str, after_update: int | None = None
                        ) -> OrderPublic | None:
        """The route as a VDA 5050 order (update 0), or update N + 1 after `after_update`
        N; None when nothing was released since."""
        response = self._send(_order(map_id, agv_id, after_update))
        return None if response.status_code == 204 else \
            OrderPublic.model_validate_json(response.content)

    def stream_events(self, map_id: str, last_event_id: int | None = None,
                      timeout: float | None = None) -> Iterator[ServerEvent]:
        """The map's events as they come (a generator: close it to disconnect)."""
        path, headers = _events(map_id, last_event_id)
        with self.http.stream("GET", self.targets.base() + path, headers=headers,
                              timeout=httpx.Timeout(timeout, connect=10.0)) as response:
            if response.status_code != 200:
                response.read()
                raise _problem(response)
            parser = _SseParser()
            for line in response.iter_lines():
                event = parser.feed(line)
                if event is not None:
                    yield event


class AsyncAgvClient:
    """Async client: the same methods as `AgvClient`, awaitable."""

    def __init__(self, base_url: str | Sequence[str] = "http://127.0.0.1:8000",
                 api_key: str | None = None, timeout: float = 30.0,
                 http: httpx.AsyncClient | None = None, retry_for: float | None = None
                 ) -> None:
        self._own = http is None
        self.targets = Targets([""] if http is not None else split_urls(base_url))
        self.retry_for = retry_for if retry_for is not None else (0.0 if http else 15.0)
        self.http = http or httpx.AsyncClient(base_url=self.targets.base(), timeout=timeout)
        self.http.headers.update(_headers(api_key))

    async def __aenter__(self) -> AsyncAgvClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        if self._own:
            await self.http.aclose()

    async def _send(self, call: _Call) -> httpx.Response:
        tries = Attempts(self.targets, call.method, call.path, self.retry_for)
        while True:
            try:
                response = await self.http.request(
                    call.method, tries.url(), params=call.params if tries.with_params()
                    else None, json=call.body, headers=tries.headers())
            except httpx.TransportError:
                pause = tries.lost()
                if pause is None:
                    raise
                await asyncio.sleep(pause)
                continue
            pause = tries.answered(response)
            if pause is None:
                return _check(call, response)
            await asyncio.sleep(pause)

    async def _get(self, call: _Call, model: type[Model]) -> Model:
        return model.model_validate_json((await self._send(call)).content)

    async def healthz(self) -> HealthPublic:
        return await self._get(_Call("GET", "/healthz"), HealthPublic)

    async def readyz(self) -> ReadyPublic:
        return await self._get(_Call("GET", "/readyz"), ReadyPublic)

    async def list_maps(self) -> list[MapPublic]:
        return (await self._get(_Call("GET", "/v1/maps"), MapList)).items

    async def create_map(self, body: MapCreate | Mapping[str, Any]) -> MapPublic:
        return await self._get(_create_map(body), MapPublic)

    async def get_map(self, map_id: str, geometry: bool = False) -> MapPublic:
        return await self._get(_get_map(map_id, geometry), MapPublic)

    async def delete_map(self, map_id: str) -> None:
        await self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}", ok=(204,)))

    async def plan_route(self, map_id: str, agv_id: str, start: NodeId | None,
                         goal: NodeId,
                         start_time: float | None = None,
                         start_heading: Heading | _Unset | None = UNSET,
                         algorithm: Literal["sipp", "paper"] = "sipp",
                         heuristic: Literal["exact", "paper", "manhattan",
                                            "euclidean"] = "exact",
                         dry_run: bool = False, replan: bool = False,
                         vehicle: VehicleCreate | Mapping[str, Any] | None = None
                         ) -> RouteCommitted:
        return await self._get(_plan_route(map_id, agv_id, start, goal, start_time,
                                           start_heading, algorithm, heuristic, dry_run,
                                           replan, vehicle),
                               RouteCommitted)

    async def plan_route_batch(self, map_id: str,
                               body: RouteBatchCreate | Mapping[str, Any]
                               ) -> RouteBatchPublic:
        return await self._get(_plan_batch(map_id, body), RouteBatchPublic)

    async def list_routes(self, map_id: str) -> list[RoutePublic]:
        return (await self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/routes"),
                                RouteList)).items

    async def create_closure(self, map_id: str, body: ClosureCreate | Mapping[str, Any]
                             ) -> ClosurePublic:
        return await self._get(_closure(map_id, method="POST", body=body), ClosurePublic)

    async def list_closures(self, map_id: str) -> list[ClosurePublic]:
        return (await self._get(_closure(map_id), ClosureList)).items

    async def get_closure(self, map_id: str, closure_id: str) -> ClosurePublic:
        return await self._get(_closure(map_id, closure_id), ClosurePublic)

    async def delete_closure(self, map_id: str, closure_id: str) -> None:
        await self._send(_closure(map_id, closure_id, "DELETE"))

    async def get_route(self, map_id: str, agv_id: str) -> RoutePublic:
        return await self._get(
            _Call("GET", f"/v1/maps/{_seg(map_id)}/routes/{_seg(agv_id)}"), RoutePublic)

    async def release_route(self, map_id: str, agv_id: str, stop_now: bool = False) -> None:
        """DELETE the route (`stop_now`: `?stop=now`, cancelOrder to a bound vehicle)."""
        await self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/routes/{_seg(agv_id)}",
                               params={"stop": "now"} if stop_now else None, ok=(204,)))

    async def list_reservations(self, map_id: str, node: NodeId | None = None,
                                agv_id: str | None = None, start: float | None = None,
                                end: float | None = None) -> list[ReservationPublic]:
        return (await self._get(_reservations(map_id, node, agv_id, start, end),
                                ReservationList)).items

    async def get_reservation(self, map_id: str, reservation_id: str) -> ReservationPublic:
        return await self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/reservations/"
                                     f"{_seg(reservation_id)}"), ReservationPublic)

    async def create_hold(self, map_id: str, agv_id: str, node: NodeId,
                          start: float | None = None, end: float | None = None
                          ) -> ReservationPublic:
        return await self._get(_hold(map_id, agv_id, node, start, end), ReservationPublic)

    async def delete_hold(self, map_id: str, reservation_id: str) -> None:
        await self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/reservations/"
                               f"{_seg(reservation_id)}", ok=(204,)))

    async def list_agvs(self, map_id: str) -> list[AgvPublic]:
        return (await self._get(_Call("GET", f"/v1/maps/{_seg(map_id)}/agvs"),
                                AgvList)).items

    async def get_agv(self, map_id: str, agv_id: str) -> AgvPublic:
        return await self._get(
            _Call("GET", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}"), AgvPublic)

    async def set_agv_idle(self, map_id: str, agv_id: str, node: NodeId,
                           heading: Heading | None = None, since: float | None = None,
                           vehicle: VehicleCreate | Mapping[str, Any] | None = None,
                           movable: bool | None = None) -> AgvPublic:
        return await self._get(_idle(map_id, agv_id, node, heading, since, vehicle,
                                     movable), AgvPublic)

    async def update_agv(self, map_id: str, agv_id: str, movable: bool | None = None,
                         vda5050: Mapping[str, str] | _Unset | None = UNSET,
                         connection: str | _Unset | None = UNSET,
                         last_error: str | _Unset | None = UNSET) -> AgvPublic:
        """PATCH: the AGV's attributes (`movable` None, the others UNSET: unchanged)."""
        return await self._get(_update_agv(map_id, agv_id, movable, vda5050=vda5050,
                                           connection=connection, last_error=last_error),
                               AgvPublic)

    async def remove_agv(self, map_id: str, agv_id: str) -> None:
        await self._send(_Call("DELETE", f"/v1/maps/{_seg(map_id)}/agvs/{_seg(agv_id)}",
                               ok=(204,)))

    async def report_progress(self, map_id: str, agv_id: str, node: NodeId | None = None,
                              time: float | None = None, step: int | None = None,
                              heading: float | None = None) -> ProgressPublic:
        """`heading`: radians, as a VDA 5050 vehicle reports it."""
        return await self._get(_progress(map_id, agv_id, node, time, step, heading),
                               ProgressPublic)

    async def report_delay(self, map_id: str, agv_id: str, until: float | None,
                           node: NodeId | None = None) -> ProgressPublic:
        return await self._get(_delay(map_id, agv_id, until, node), ProgressPublic)

    async def get_clock(self, map_id: str) -> ClockPublic:
        return await self._get(_clock(map_id), ClockPublic)

    async def advance_clock(self, map_id: str, time: float) -> ClockPublic:
        return await self._get(_clock(map_id, time), ClockPublic)

    async def get_route_order(self, map_id: str, agv_id: str,
                              after_update: int | None = None) -> OrderPublic | None:
        response = await self._send(_order(map_id, agv_id, after_update))
        return None if response.status_code == 204 else \
            OrderPublic.model_validate_json(response.content)

    async def stream_events(self, map_id: str, last_event_id: int | None = None,
                            timeout: float | None = None) -> AsyncIterator[ServerEvent]:
        path, headers = _events(map_id, last_event_id)
        async with self.http.stream("GET", self.targets.base() + path, headers=headers,
                                    timeout=httpx.Timeout(timeout, connect=10.0)
                                    ) as response:
            if response.status_code != 200:
                await response.aread()
                raise _problem(response)
            parser = _SseParser()
            async for line in response.aiter_lines():
                event = parser.feed(line)
                if event is not None:
                    yield event
