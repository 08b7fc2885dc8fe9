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


class ProblemTypePublic(BaseModel):
    type: str
    title: str
    status: int
    description: str
