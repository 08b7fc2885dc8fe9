"""Service configuration: pydantic-settings, every field from an `AGV_` environment variable.

    AGV_HOST=0.0.0.0 AGV_PORT=9000 AGV_API_KEYS=key-1,key-2 agv-planner serve
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """What the service reads at start. Every limit answers a 4xx/503 that names it."""

    model_config = SettingsConfigDict(env_prefix="AGV_", extra="ignore", frozen=True)

    host: str = Field("127.0.0.1", description="Interface `agv-planner serve` binds to.")
    port: int = Field(8000, ge=0, le=65535, description="TCP port of `agv-planner serve`.")
    log_level: str = Field("info", description="uvicorn's log level.")
    demo_map: bool = Field(
        True, description="Preload the paper's 8×8 grid as map `paper-8x8` (default vehicle)."
    )
    api_keys: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Comma-separated keys; when set, every /v1 request needs "
        "`Authorization: Bearer <key>`. Empty: the service is open.",
    )
    max_maps: int = Field(100, ge=1, description="Maps held at once (409 /limit-reached).")
    max_nodes: int = Field(
        250_000, ge=1, description="Nodes (grid cells) per map (422 /map-too-large)."
    )
    max_agvs: int = Field(10_000, ge=1, description="AGVs per map (409 /limit-reached).")
    max_body_bytes: int = Field(
        8 * 2**20, ge=1024, description="Largest request body (413 /payload-too-large)."
    )
    planning_max_expansions: int = Field(
        200_000, ge=1, description="States one search may expand (503 /planning-budget-exceeded)."
    )
    planning_max_seconds: float = Field(
        5.0, gt=0, description="Seconds one search may run (503 /planning-budget-exceeded)."
    )
    batch_max_seconds: float = Field(
        30.0, gt=0, description="Seconds one route batch may plan, every order it tries "
        "together (503 /planning-budget-exceeded, with how far it got)."
    )
    planning_engine: Literal["native", "python"] | None = Field(
        None, description="Which SIPP plans: `native` (the compiled engine, the default when "
        "built) or `python` (app/core/sipp.py, the reference)."
    )
    heuristic_cache_mb: int = Field(
        256, ge=1, description="Memory for cached exact-heuristic tables (LRU), MiB."
    )
    vda_manufacturer: str = Field(
        "agv-planner", description="VDA 5050 `manufacturer` of the orders the service answers "
        "(default of the `manufacturer` query parameter)."
    )
    state_path: str = Field(
        "", description="SQLite file the service keeps its state in (every answered change "
        "is on disk first; restored on start). Empty: memory only.")
    state_url: str = Field(
        "", description="PostgreSQL database the service keeps its state in instead "
        "(`postgresql://USER@HOST:PORT/DB`): several instances on one database, one the "
        "leader, the others followers taking over when it dies. Wins over AGV_STATE_PATH.")
    advertise_url: str = Field(
        "", description="The URL other instances send writes to while this one leads "
        "(their 307s). Empty: http://AGV_HOST:AGV_PORT.")
    state_compact_ops: int = Field(
        5000, ge=1, description="Operations recorded for a map before they are replaced "
        "by a snapshot of it (keeps the state file small).")
    idempotency_ttl_hours: float = Field(
        24.0, gt=0, description="How long the answer to a POST with an Idempotency-Key is "
        "kept for its retries.")
    events_keepalive_seconds: float = Field(
        15.0, gt=0, description="A comment line on an idle event stream this often."
    )

    @field_validator("state_url")
    @classmethod
    def _postgres_url(cls, value: str) -> str:
        if value and not value.startswith(("postgresql://", "postgres://")):
            raise ValueError("AGV_STATE_URL must be a postgresql:// URL (or empty)")
        return value

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: Any) -> Any:
        if isinstance(value, str):
            return [key.strip() for key in value.split(",") if key.strip()]
        return value
