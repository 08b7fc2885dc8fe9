"""The FastAPI app: `create_app(settings)` builds one; `app` is the default instance, with
the paper's 8×8 grid preloaded as map `paper-8x8` (AGV_DEMO_MAP=false turns that off).

State lives in memory, in the app (and with AGV_STATE_PATH on disk, or with AGV_STATE_URL
in PostgreSQL, too): run one worker per instance.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import uuid
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from types import FrameType
from typing import Any

import fastapi_offline
from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from app.api.deps import AppState
from app.api.errors import install_error_handlers
from app.api.idempotency import IdempotencyMiddleware, MemoryAnswers
from app.api.leader import LeaderMiddleware
from app.api.logs import AuditJournal
from app.api.metrics import MetricsMiddleware
from app.api.middleware import ApiKeyMiddleware, BodyLimitMiddleware
from app.api.openapi import TAGS, install_openapi
from app.api.routes import (
    agvs,
    batches,
    clock,
    closures,
    events,
    health,
    maps,
    metrics,
    reservations,
    routes,
    web,
)
from app.api.routes.web import STATIC_DIR
from app.core import (
    HeuristicCache,
    MapRegistry,
    PlanningBudget,
    PlanningEngine,
    VehicleProfile,
    grid_map,
)
from app.core.journal import NO_JOURNAL, SNAPSHOT_FORMAT, ReplayFailed
from app.pg_store import PostgresStore
from app.replica import Replica, SingleInstance
from app.settings import Settings
from app.storage import JournalStore, MapRecord, SqliteStore, StateUnreadable, StoreFailed
from app.version import VERSION

__all__ = ["DEMO_MAP_ID", "app", "create_app"]

log = logging.getLogger("app")

DEMO_MAP_ID = "paper-8x8"

DESCRIPTION = """\
Conflict-free, turn-aware route planning for warehouse AGVs over reserved time windows.

Register a map (a grid, a graph or a MovingAI map) with its vehicle profile, then ask for
routes: each is the earliest-arriving route that conflicts with no window already held
(node windows with clearance, lanes in both directions, no overtaking) and is committed
as a set of windows that later routes plan around. Times are seconds on the client's
clock (the server's Unix clock when left out); node ids are integers or strings.

Errors are RFC 9457 `application/problem+json`; `GET /problems/{slug}` describes each type.
When the service runs with API keys (`AGV_API_KEYS`), every `/v1` request needs
`Authorization: Bearer <key>`. State is in memory (and with AGV_STATE_PATH in an SQLite
file too, restored on start): the service runs as one process.
"""


def _store(settings: Settings) -> JournalStore | None:
    """AGV_STATE_URL's database, else AGV_STATE_PATH's file, else none (memory only)."""
    if settings.state_url:
        return PostgresStore(settings.state_url, settings.state_compact_ops,
                             instance=uuid.uuid4().hex[:12],
                             advertise_url=_advertise_url(settings))
    if settings.state_path:
        return SqliteStore(settings.state_path, settings.state_compact_ops)
    return None


def _advertise_url(settings: Settings) -> str:
    return settings.advertise_url.rstrip("/") or f"http://{settings.host}:{settings.port}"


def _registry(settings: Settings) -> tuple[MapRegistry, JournalStore | None,
                                           list[MapRecord]]:
    """The maps, restored from the store when there is one (StateUnreadable if it cannot
    be read back: the service must not start on a state it cannot trust)."""
    store = _store(settings)
    registry = MapRegistry(
        max_maps=settings.max_maps,
        max_nodes=settings.max_nodes,
        max_agvs=settings.max_agvs,
        budget=PlanningBudget(settings.planning_max_expansions,
                              settings.planning_max_seconds),
        cache=HeuristicCache(max_bytes=settings.heuristic_cache_mb * 2**20),
        store=AuditJournal(store or NO_JOURNAL),
        engine=PlanningEngine.named(settings.planning_engine),
    )
    records: list[MapRecord] = []
    if store is not None:
        records = store.load()
        try:
            registry.restore((m.map_id, m.snapshot, m.ops) for m in records)
        except ReplayFailed as exc:
            raise StateUnreadable(store.name, str(exc)) from exc
        log.info("restored %d maps from %s", len(registry.all()), store.name)
        if isinstance(store, SqliteStore):
            # Snapshots of an older format (pickles) are written anew now, read once only.
            # (PostgreSQL: a follower must not write, and a leader takes changes as soon as
            # it leads; there they are rewritten at each map's next snapshot.)
            try:
                upgraded = store.rewrite_upgraded()
            except StoreFailed as exc:  # latched: changes answer 503, as after any failure
                log.error("could not rewrite the older snapshots: %s", exc)
            else:
                if upgraded:
                    log.info("rewrote the snapshots of %d maps in format %d in %s",
                             len(upgraded), SNAPSHOT_FORMAT, store.name)
    return registry, store, records


def _chain_shutdown_signals(on_signal: Callable[[], None]) -> None:
    """Under a plain `uvicorn app.main:app`, end the event streams on SIGINT/SIGTERM
    before uvicorn waits for open connections (it would wait for them forever)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous = signal.getsignal(sig)
        if not callable(previous):
            continue

        def handler(signum: int, frame: FrameType | None,
                    previous: Callable[[int, FrameType | None], Any] = previous) -> None:
            on_signal()
            previous(signum, frame)

        signal.signal(sig, handler)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    registry, store, records = _registry(settings)
    state = AppState(settings=settings, registry=registry)

    def add_demo_map() -> None:
        if settings.demo_map and DEMO_MAP_ID not in registry:  # (kept across restarts)
            registry.add(grid_map(8, 8), VehicleProfile(), DEMO_MAP_ID)

    if isinstance(store, PostgresStore):
        # Only a leader writes, the demo map too: a follower gets it from the journal.
        replica = Replica(store, registry, state.streams, on_lead=add_demo_map)
        replica.start({r.map_id: (r.added, r.seq) for r in records})
        state.replica = replica
    else:
        state.replica = SingleInstance(_advertise_url(settings) if settings.advertise_url
                                       else None)
        add_demo_map()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        state.ready = True
        state.streams.closed = False
        _chain_shutdown_signals(state.streams.close_all)
        yield
        state.ready = False
        state.streams.close_all()
        state.replica.stop()
        state.registry.store.close()  # (a clean stop folds the WAL into the file)

    app = FastAPI(
        title="agv-planner",
        version=VERSION,
        summary="Conflict-free route planning for warehouse AGVs",
        description=DESCRIPTION,
        openapi_tags=TAGS,
        license_info={"name": "MIT"},
        lifespan=lifespan,
        docs_url=None,  # served below from local assets: the machines may have no internet
        redoc_url=None,
    )
    _install_offline_docs(app)
    app.state.agv = state
    install_error_handlers(app)
    for module in (maps, routes, batches, reservations, closures, agvs, clock, events, health,
                   metrics, web):
        app.include_router(module.router)
    if STATIC_DIR.is_dir():
        app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    install_openapi(app)
    # Added later = further out: the API key is checked before anything but the metrics,
    # the body's size before its Idempotency-Key.
    app.add_middleware(IdempotencyMiddleware, answers=store or MemoryAnswers(),
                       ttl_seconds=settings.idempotency_ttl_hours * 3600)
    # Outside the keys: a follower sends a write on before it could be looked up.
    app.add_middleware(LeaderMiddleware, status=lambda: state.replica)
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes)
    app.add_middleware(ApiKeyMiddleware, keys=settings.api_keys)
    app.add_middleware(MetricsMiddleware, metrics=state.metrics)  # counts the 401s too
    return app


def _install_offline_docs(app: FastAPI) -> None:
    """Swagger UI and ReDoc at /docs and /redoc with their assets from the package
    fastapi-offline, mounted at /docs-assets, instead of FastAPI's default CDN."""
    assets = Path(fastapi_offline.__file__).resolve().parent / "static"
    app.mount("/docs-assets", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url="/openapi.json", title="agv-planner — Swagger UI",
            swagger_js_url="/docs-assets/swagger-ui-bundle.js",
            swagger_css_url="/docs-assets/swagger-ui.css",
            swagger_favicon_url="/docs-assets/favicon.png",
        )

    @app.get("/redoc", include_in_schema=False)
    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url="/openapi.json", title="agv-planner — ReDoc",
            redoc_js_url="/docs-assets/redoc.standalone.js",
            redoc_favicon_url="/docs-assets/favicon.png", with_google_fonts=False,
        )


def __getattr__(name: str) -> FastAPI:
    """`app`, the default instance, is made on first use (`uvicorn app.main:app`), not on
    import: importing create_app must not open the state file a second time."""
    if name == "app":
        global app
        app = create_app()
        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


app: FastAPI
