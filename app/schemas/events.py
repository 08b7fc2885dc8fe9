"""Payloads of the events stream that are not resources themselves."""

from __future__ import annotations

from pydantic import BaseModel, Field

__all__ = ["AgvRemovedData", "ResetData"]


class ResetData(BaseModel):
    """Sent instead of missed events that are no longer kept: refetch the state."""

    last_event_id: int = Field(description="The newest event id now; live events follow.")
    reason: str


class AgvRemovedData(BaseModel):
    agv_id: str
