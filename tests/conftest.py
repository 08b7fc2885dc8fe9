"""Fixtures every test may ask for: a factory of apps with chosen settings and a
TestClient of the default one (with the demo map). The helpers behind them live in
tests/support/apps.py."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from tests.support.apps import make_app


@pytest.fixture
def app_factory() -> Callable[..., FastAPI]:
    return make_app


@pytest.fixture
def client() -> Iterator[TestClient]:
    with TestClient(make_app()) as c:
        yield c
