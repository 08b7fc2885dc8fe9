"""The OpenAPI document as a product: error responses as `application/problem+json`, the
API-key scheme, 401/403 on `/v1`, 413 where there is a body."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic.json_schema import models_json_schema

from app.api.errors import PROBLEM_MEDIA_TYPE, PROBLEM_TYPES
from app.schemas import Problem, ValidationProblem

__all__ = ["TAGS", "install_openapi", "problems"]

TAGS = [
    {"name": "maps", "description": "Warehouse maps (grids or graphs) and their vehicle "
     "profile. Each map has its own AGVs, windows and clock."},
    {"name": "routes", "description": "Plan and commit conflict-free routes; release them."},
    {"name": "reservations", "description": "The time windows held at nodes (by routes, "
     "idle AGVs and direct holds), and direct holds."},
    {"name": "agvs", "description": "AGVs standing idle, progress along routes, removal."},
    {"name": "execution", "description": "The map's clock (reports and heartbeats): release "
     "and re-timing when the fleet runs off its timetable (planning-model §7)."},
    {"name": "closures", "description": "Closed nodes and lanes (a spill, maintenance): "
     "nothing plans through them; routes that meet them wait or re-plan."},
    {"name": "events", "description": "A live Server-Sent Events stream of every change."},
    {"name": "operations", "description": "Health, readiness, metrics, problem types."},
    {"name": "web", "description": "The web view."},
]

_BY_STATUS: dict[int, list[str]] = {}
for _slug, _kind in PROBLEM_TYPES.items():
    _BY_STATUS.setdefault(_kind.status, []).append(_kind.uri)


_VALIDATION = ("Validation failed (`/problems/validation-error`, with `errors` naming each "
               "field at fault), or the request is not meaningful on this map "
               "(`/problems/unknown-node`, `/problems/invalid-request`).")


def problems(*codes: int, **descriptions: str) -> dict[int | str, dict[str, Any]]:
    """`responses=` for an operation: each code documented with the problem types it may
    carry (`descriptions` may override per code, as `d409="..."`)."""
    out: dict[int | str, dict[str, Any]] = {}
    for code in codes:
        text = descriptions.get(f"d{code}")
        if text is None and code == 422:
            text = _VALIDATION
        if text is None:
            kinds = ", ".join(f"`{uri}`" for uri in _BY_STATUS.get(code, []))
            text = f"Problem ({kinds})" if kinds else "Problem"
        model = ValidationProblem if code == 422 else Problem
        out[code] = {"model": model, "description": text}
    return out


_AUTH = {
    "401": "No API key, or not `Bearer <key>` (only when the service has API keys); "
           "`WWW-Authenticate: Bearer`.",
    "403": "An API key the service does not know.",
}


def _ref(name: str) -> dict[str, Any]:
    return {"$ref": f"#/components/schemas/{name}"}


_IDEMPOTENCY_KEY = {
    "name": "Idempotency-Key", "in": "header", "required": False,
    "schema": {"type": "string", "minLength": 1, "maxLength": 255},
    "example": "0b7c3f9e-3d1a-4f4e-9a53-1c2d3e4f5a6b",
    "description": "Makes a retry safe: the same key and body again get the first answer "
    "(`Idempotent-Replayed: true`) and commit nothing twice, also across a restart; the "
    "same key with another body is `422 /problems/idempotency-key-reused`, while the first "
    "request still runs `409 /problems/idempotency-key-in-use`. Scoped by API key, method "
    "and path, journaled with the change (any instance that leads later knows it), "
    "kept AGV_IDEMPOTENCY_TTL_HOURS (24 h).",
}


_FOLLOWER = ("Sent to a follower (several instances on one database, AGV_STATE_URL): "
             "repeat the request, body and Idempotency-Key included, at `Location`, the "
             "leader.")


def _post_process(doc: dict[str, Any]) -> dict[str, Any]:
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    doc["components"]["securitySchemes"] = {
        "bearerAuth": {
            "type": "http",
            "scheme": "bearer",
            "description": "Only when the service runs with `AGV_API_KEYS`: every `/v1` "
                           "request then needs `Authorization: Bearer <key>` (the events "
                           "stream also takes `?access_token=<key>`).",
        }
    }
    for path, item in doc.get("paths", {}).items():
        for method, op in item.items():
            if not isinstance(op, dict) or "responses" not in op:
                continue
            responses: dict[str, Any] = op["responses"]
            if path.startswith("/v1"):
                op["security"] = [{"bearerAuth": []}]
                for code, text in _AUTH.items():
                    responses.setdefault(code, {"description": text})
            if "requestBody" in op:
                responses.setdefault("413", {"description": "The body is over "
                                             "AGV_MAX_BODY_BYTES (`/problems/payload-too-large`)."})
            if method in ("post", "put", "patch", "delete"):
                op.setdefault("parameters", []).append(_IDEMPOTENCY_KEY)
            if path.startswith("/v1") and (method != "get" or path.endswith("/order")):
                responses.setdefault("307", {"description": _FOLLOWER, "headers": {
                    "Location": {"description": "The leader's URL, same path and query.",
                                 "schema": {"type": "string"}}}})
                responses.setdefault("503", {"description": "No leader at the moment "
                                             "(`/problems/no-leader`, `Retry-After`)."})
            for code, response in responses.items():
                if code == "201":
                    response["headers"] = {"Location": {
                        "description": "The path of the new resource.",
                        "schema": {"type": "string"}}}
                if not code.isdigit() or int(code) < 400:
                    continue
                schema = _ref("ValidationProblem" if code == "422" else "Problem")
                if code == "422" and response.get("description") == "Validation Error":
                    response["description"] = _VALIDATION
                response["content"] = {PROBLEM_MEDIA_TYPE: {"schema": schema}}
                if code == "401":
                    response["headers"] = {"WWW-Authenticate": {
                        "description": "`Bearer`", "schema": {"type": "string"}}}
            op["responses"] = dict(sorted(responses.items()))
    for unused in ("HTTPValidationError", "ValidationError"):
        schemas.pop(unused, None)
    _, defs = models_json_schema([(Problem, "validation"), (ValidationProblem, "validation")],
                                 ref_template="#/components/schemas/{model}")
    for name, schema in defs.get("$defs", {}).items():
        schemas.setdefault(name, schema)
    doc["components"]["schemas"] = dict(sorted(schemas.items()))
    return doc


def install_openapi(app: FastAPI) -> None:
    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            doc = get_openapi(
                title=app.title,
                version=app.version,
                openapi_version=app.openapi_version,
                summary=app.summary,
                description=app.description,
                routes=app.routes,
                tags=app.openapi_tags,
                servers=app.servers,
                license_info=app.license_info,
            )
            app.openapi_schema = _post_process(doc)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
