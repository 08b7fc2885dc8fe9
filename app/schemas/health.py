"""Liveness, readiness and the problem-type catalogue."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

__all__ = ["HealthPublic", "ProblemTypePublic", "ReadyPublic"]


class HealthPublic(BaseModel):
    status: Literal["ok"]
    version: str


class ReadyPublic(BaseModel):
    status: Literal["ready"]
    maps: int = Field(description="Maps held.")
    role: Literal["leader", "follower"] = Field(
        description="`leader` takes writes (a single instance is one); a `follower` serves "
        "reads and answers writes with `307` to the leader.")
    leader: str | None = Field(
        description="The leader's URL (AGV_ADVERTISE_URL), null while there is none "
        "(or, alone, when none is set).")
    lag_s: float = Field(
        description="Seconds this instance may be behind the database's journal (0 on the "
        "leader); a follower is ready at 1 or less.")


class ProblemTypePublic(BaseModel):
    type: str
    title: str
    status: int
    description: str
