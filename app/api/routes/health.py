"""`/healthz`, `/readyz` and the problem-type catalogue (`/problems/{slug}`)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path

from app.api.deps import StateDep
from app.api.errors import PROBLEM_TYPES, ApiProblem
from app.api.openapi import problems
from app.schemas import HealthPublic, ProblemTypePublic, ReadyPublic
from app.version import VERSION

router = APIRouter(tags=["operations"])



@router.get(
    "/healthz",
    operation_id="healthz",
    response_description="Alive.",
    summary="Liveness",
    description="`200` while the process serves HTTP. Never needs an API key.",
)
async def healthz() -> HealthPublic:
    return HealthPublic(status="ok", version=VERSION)


@router.get(
    "/readyz",
    operation_id="readyz",
    response_description="Ready to plan.",
    summary="Readiness",
    description="`200` when the service is ready to plan (started, not shutting down): the "
    "leader, or a follower at most 1 s behind the journal; else `503 /problems/not-ready` "
    "with the same `role`, `leader` and `lag_s` (a follower catching up, the database "
    "unreachable). Never needs an API key.",
    responses=problems(503),
)
async def readyz(state: StateDep) -> ReadyPublic:
    replica = state.replica
    role = "leader" if replica.role == "leader" else "follower"
    leader, lag = replica.leader_url(), round(replica.lag_s(), 3)
    if not state.ready:
        raise ApiProblem("not-ready", "the service is shutting down", role=role,
                         leader=leader, lag_s=lag)
    if not replica.ready():
        why = ("this leader lost its database session" if role == "leader" else
               f"this follower is {lag} s behind the journal (or the database is "
               "unreachable)")
        raise ApiProblem("not-ready", why, role=role, leader=leader, lag_s=lag)
    return ReadyPublic(status="ready", maps=len(state.registry.all()), role=role,
                       leader=leader, lag_s=lag)


@router.get(
    "/problems/{slug}",
    operation_id="get_problem_type",
    response_description="The problem type.",
    summary="Describe a problem type",
    description="What a problem `type` (`/problems/no-route`, …) of this API means.",
    responses=problems(404, 422),
)
async def get_problem_type(
    slug: Annotated[str, Path(max_length=64, description="The last part of the `type`.",
                              examples=["no-route"])],
) -> ProblemTypePublic:
    kind = PROBLEM_TYPES.get(slug)
    if kind is None:
        raise ApiProblem("not-found", f"no problem type {slug!r}; known: "
                         + ", ".join(sorted(PROBLEM_TYPES)))
    return ProblemTypePublic(type=kind.uri, title=kind.title, status=kind.status,
                             description=kind.description)
