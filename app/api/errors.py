"""RFC 9457 problem+json for every error: the catalogue of problem types, the mapping of
core errors to them, and the exception handlers (FastAPI's own 404/405/422 included)."""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.core import errors as core
from app.core.batch import BatchFailed, BatchOutOfTime, BatchRequestFailed
from app.storage import StoreFailed

__all__ = [
    "PROBLEM_MEDIA_TYPE",
    "PROBLEM_TYPES",
    "ApiProblem",
    "ProblemType",
    "install_error_handlers",
    "problem_response",
]

log = logging.getLogger("app.api")

PROBLEM_MEDIA_TYPE = "application/problem+json"
PROBLEM_PREFIX = "/problems/"


@dataclass(frozen=True, slots=True)
class ProblemType:
    slug: str
    status: int
    title: str
    description: str

    @property
    def uri(self) -> str:
        return PROBLEM_PREFIX + self.slug


_TYPES = [
    ProblemType("validation-error", 422, "Request validation failed",
                "The request does not match the schema; `errors` names every field at fault."),
    ProblemType("invalid-map", 422, "Invalid map",
                "The map description is inconsistent (a dangling or too short arc, a "
                "duplicate node, ...); `detail` names the problem."),
    ProblemType("map-too-large", 422, "Map too large",
                "The map has more nodes than the service takes per map (AGV_MAX_NODES)."),
    ProblemType("invalid-vehicle", 422, "Invalid vehicle profile",
                "The vehicle profile breaks a rule of the planning model; `detail` says "
                "what would work (e.g. the smallest clearance)."),
    ProblemType("invalid-request", 422, "Invalid request",
                "The request cannot be carried out as asked (a heading, a time, a node "
                "not on the route)."),
    ProblemType("unknown-node", 422, "Unknown node",
                "A node id that the map does not have (or that is blocked)."),
    ProblemType("unauthorized", 401, "API key required",
                "This service has API keys: send `Authorization: Bearer <key>`."),
    ProblemType("forbidden", 403, "Unknown API key", "The API key is not one of the service's."),
    ProblemType("not-found", 404, "Not found", "No such map, route, AGV, reservation or path."),
    ProblemType("method-not-allowed", 405, "Method not allowed",
                "The path exists but not with this method; `Allow` lists the methods."),
    ProblemType("conflict", 409, "Conflict",
                "The request collides with what is already there (an id in use, a node "
                "held by someone else, a window that goes with its route)."),
    ProblemType("no-route", 409, "No conflict-free route",
                "No conflict-free route exists against the windows already held (or the "
                "goal can never be reached); nothing was committed. A route batch's "
                "refusal names the AGVs it could not fit (`agv_ids`) and how many orders it tried "
                "(`orders_tried`)."),
    ProblemType("route-rejected", 409, "Route failed validation",
                "The planned route (the `paper` algorithm) would conflict with a held "
                "window; it was not committed."),
    ProblemType("agv-bound", 409, "AGV bound elsewhere",
                "The AGV holds a route or stands idle: its next route must start where "
                "and when it is bound; `detail` says where and from when."),
    ProblemType("closure-refused", 409, "Closure refused",
                "A closure with `replan`: some affected routes cannot be re-planned around "
                "it (`agv_ids` names them, `detail` says why); nothing changed."),
    ProblemType("limit-reached", 409, "Limit reached",
                "A configured limit (maps, AGVs per map) is reached; `detail` names it."),
    ProblemType("payload-too-large", 413, "Request body too large",
                "The request body is larger than the service takes (AGV_MAX_BODY_BYTES)."),
    ProblemType("http-error", 400, "HTTP error", "An HTTP-level error."),
    ProblemType("internal-error", 500, "Internal server error",
                "A bug in the service: nothing was committed by the failed request."),
    ProblemType("planning-budget-exceeded", 503, "Planning budget exceeded",
                "The search expanded more states, or ran longer, than its budget "
                "(AGV_PLANNING_MAX_EXPANSIONS, AGV_PLANNING_MAX_SECONDS); nothing was "
                "committed. `expanded` and `elapsed_ms` say how far it got; a route batch "
                "out of its own budget (AGV_BATCH_MAX_SECONDS) also says how many AGVs "
                "fitted in its best order (`planned`) and how many orders it tried "
                "(`orders_tried`)."),
    ProblemType("not-ready", 503, "Not ready", "The service is starting or shutting down."),
    ProblemType("idempotency-key-reused", 422, "Idempotency-Key used with another body",
                "A POST carried an Idempotency-Key that an earlier request with a different "
                "body used: a new request needs a new key."),
    ProblemType("idempotency-key-in-use", 409, "Idempotency-Key still in use",
                "A request with the same Idempotency-Key is still running: retry once it "
                "has answered to get that answer."),
    ProblemType("idempotent-answer-lost", 409, "Answer lost, request done",
                "The request with this Idempotency-Key was carried out, but the service "
                "stopped before its answer was kept: nothing was done twice; read the "
                "resource to see the result."),
    ProblemType("no-leader", 503, "No leader",
                "Several instances share one database (AGV_STATE_URL) and none of them "
                "leads at the moment (or this one lost its database session): a write "
                "can be taken nowhere now; retry after `Retry-After` seconds."),
    ProblemType("state-store-failed", 503, "State could not be saved",
                "The state file (AGV_STATE_PATH) failed to take a change: it was not "
                "answered as done, and no later change is taken until the service is "
                "restarted (which restores every change answered before)."),
]
PROBLEM_TYPES: dict[str, ProblemType] = {t.slug: t for t in _TYPES}


class ApiProblem(Exception):
    """Raised by the HTTP layer for a problem of a catalogued type."""

    def __init__(self, slug: str, detail: str, status: int | None = None,
                 headers: Mapping[str, str] | None = None, **extra: Any) -> None:
        super().__init__(detail)
        self.kind = PROBLEM_TYPES[slug]
        self.detail = detail
        self.status = status or self.kind.status
        self.headers = dict(headers or {})
        self.extra = extra


def problem_body(slug: str, detail: str, status: int | None = None,
                 instance: str | None = None, title: str | None = None,
                 **extra: Any) -> dict[str, Any]:
    kind = PROBLEM_TYPES[slug]
    body: dict[str, Any] = {"type": kind.uri, "title": title or kind.title,
                            "status": status or kind.status, "detail": detail}
    if instance is not None:
        body["instance"] = instance
    body.update(extra)
    return body


def problem_response(slug: str, detail: str, status: int | None = None,
                     instance: str | None = None, headers: Mapping[str, str] | None = None,
                     title: str | None = None, **extra: Any) -> JSONResponse:
    body = problem_body(slug, detail, status, instance, title, **extra)
    out = dict(headers or {})
    if body["status"] == 503:  # the contract: every 503 says when to come back
        out.setdefault("Retry-After", "5")
    return JSONResponse(body, status_code=body["status"], headers=out,
                        media_type=PROBLEM_MEDIA_TYPE)


# -- core errors --------------------------------------------------------------------------------
# Most specific first: the first isinstance match wins.
_CORE: list[tuple[type[core.CoreError], str]] = [
    (core.UnknownNode, "unknown-node"),
    (core.InvalidRequest, "invalid-request"),
    (core.InvalidMap, "invalid-map"),
    (core.InvalidProfile, "invalid-vehicle"),
    (core.NotFound, "not-found"),
    (core.NoRoute, "no-route"),
    (core.RouteRejected, "route-rejected"),
    (core.AgvBound, "agv-bound"),
    (core.ClosureRefused, "closure-refused"),
    (core.Conflict, "conflict"),
    (core.LimitReached, "limit-reached"),
    (core.PlanningBudgetExceeded, "planning-budget-exceeded"),
]


#: What a client can do about a core error, said in HTTP (the core names it by a key).
REMEDIES: dict[str, str] = {
    "remove-map-or-rename": "DELETE it first or choose another id",
    "remove-a-map": "DELETE one first",
    "list-maps": "GET /v1/maps lists the maps there are",
    "remove-route-or-agv": "DELETE the route, or the AGV",
    "raise-heuristic-cache": "or raise AGV_HEURISTIC_CACHE_MB",
}


def core_problem(exc: core.CoreError) -> ApiProblem:
    if isinstance(exc, BatchRequestFailed):  # one request of a batch: its own problem
        problem = core_problem(exc.cause)
        problem.detail = f"requests[{exc.index}] (AGV {exc.agv_id!r}): {problem.detail}"
        problem.extra["index"] = exc.index
        return problem
    slug = next((s for cls, s in _CORE if isinstance(exc, cls)), "invalid-request")
    detail = exc.detail
    if exc.remedy is not None:
        detail = f"{detail}: {REMEDIES[exc.remedy]}"
    extra: dict[str, Any] = {}
    headers: dict[str, str] = {}
    if isinstance(exc, core.PlanningBudgetExceeded):
        extra = {"expanded": exc.expanded, "elapsed_ms": round(exc.elapsed_ms, 3)}
        headers["Retry-After"] = "1"
    if isinstance(exc, core.ClosureRefused):
        extra = {"agv_ids": exc.agv_ids}
    elif isinstance(exc, BatchFailed):
        extra = {"agv_ids": exc.agv_ids, "orders_tried": exc.orders_tried}
    elif isinstance(exc, BatchOutOfTime):
        extra.update(planned=exc.planned, orders_tried=exc.orders_tried)
    return ApiProblem(slug, detail, headers=headers, **extra)


# -- handlers -----------------------------------------------------------------------------------
def _loc_text(loc: Sequence[Any]) -> str:
    return ".".join(str(part) for part in loc)


async def _api_problem(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiProblem)
    return problem_response(exc.kind.slug, exc.detail, exc.status, request.url.path,
                            exc.headers, **exc.extra)


async def _store_failed(request: Request, exc: Exception) -> JSONResponse:
    log.error("state store: %s", exc)
    return await _api_problem(request, ApiProblem("state-store-failed", str(exc),
                                                  headers={"Retry-After": "30"}))


async def _core_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, core.CoreError)
    return await _api_problem(request, core_problem(exc))


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {"loc": [p if isinstance(p, int) else str(p) for p in e.get("loc", ())],
         "msg": str(e.get("msg", "")), "type": str(e.get("type", ""))}
        for e in exc.errors()
    ]
    if errors:
        first = errors[0]
        detail = f"{_loc_text(first['loc'])}: {first['msg']}"
        if len(errors) > 1:
            detail += f" (and {len(errors) - 1} more in 'errors')"
    else:
        detail = "the request does not match the schema"
    return problem_response("validation-error", detail, 422, request.url.path, errors=errors)


_HTTP_SLUGS = {401: "unauthorized", 403: "forbidden", 404: "not-found",
               405: "method-not-allowed", 409: "conflict", 413: "payload-too-large",
               422: "invalid-request", 503: "not-ready"}


def _allowed_methods(request: Request) -> str:
    """Every method the OpenAPI document has on this path (Starlette's 405 names only the
    methods of the first route that matched the path)."""
    app = request.app
    table: list[tuple[re.Pattern[str], set[str]]] | None = getattr(
        app.state, "allow_table", None)
    if table is None:
        table = []
        for template, item in app.openapi().get("paths", {}).items():
            regex = re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template))
            table.append((re.compile(f"^{regex}$"), {m.upper() for m in item}))
        app.state.allow_table = table
    methods: set[str] = set()
    for compiled, found in table:
        if compiled.match(request.url.path):
            methods |= found
    return ", ".join(sorted(methods))


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if exc.status_code == 400 and exc.detail == "There was an error parsing the body":
        # FastAPI's answer to a body that is not even text; invalid JSON is a 422 there.
        msg = "the body is not valid JSON (UTF-8 text)"
        return problem_response("validation-error", f"body: {msg}", 422, request.url.path,
                                errors=[{"loc": ["body"], "msg": msg, "type": "json_invalid"}])
    slug = _HTTP_SLUGS.get(exc.status_code, "http-error")
    detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
    if exc.status_code == 404 and detail == "Not Found":
        detail = f"there is no {request.url.path!r} here: GET /docs lists the endpoints"
    headers = dict(exc.headers or {})
    if exc.status_code == 405:
        allow = _allowed_methods(request)
        if allow:
            headers = {k: v for k, v in headers.items() if k.lower() != "allow"}
            headers["Allow"] = allow
        detail = f"{request.method} is not allowed on {request.url.path!r}" + (
            f"; allowed: {allow}" if allow else "")
    title = None
    if slug == "http-error":
        try:
            title = HTTPStatus(exc.status_code).phrase
        except ValueError:
            title = "HTTP error"
    return problem_response(slug, detail, exc.status_code, request.url.path, headers,
                            title=title)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path)
    return problem_response("internal-error",
                            "the service failed on this request (a bug, logged); nothing "
                            "was committed by it", 500, request.url.path)


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ApiProblem, _api_problem)
    app.add_exception_handler(core.CoreError, _core_error)
    app.add_exception_handler(StoreFailed, _store_failed)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
