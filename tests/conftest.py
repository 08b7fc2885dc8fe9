"""Fixtures every test may ask for: a factory of apps with chosen settings and a
TestClient of the default one (with the demo map). The helpers behind them live in
tests/support/apps.py."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from tests.support.apps import make_app
from tests.support.postgres import PgServer, running_postgres


@pytest.fixture
def app_factory() -> Callable[..., FastAPI]:
    return make_app


@pytest.fixture
def client() -> Iterator[TestClient]:
    with TestClient(make_app()) as c:
        yield c


@pytest.fixture(scope="session")
def pg_server() -> Iterator[PgServer]:
    """One real PostgreSQL server per test process (skips where none can be run)."""
    with running_postgres() as server:
        yield server


@pytest.fixture
def pg_url(pg_server: PgServer) -> str:
    """A new, empty database of that server."""
    return pg_server.database()


@pytest.fixture(params=["sqlite", "postgresql"])
def state_store(request: pytest.FixtureRequest, tmp_path: Path) -> dict[str, str]:
    """The settings of a durable store: the SQLite file, then a PostgreSQL database (one
    place for each test, kept across the apps the test makes)."""
    if request.param == "sqlite":
        return {"state_path": str(tmp_path / "state.db")}
    return {"state_url": request.getfixturevalue("pg_url")}
