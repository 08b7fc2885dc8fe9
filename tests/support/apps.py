"""Serving the app in tests: an app with chosen settings, a real uvicorn (in a thread, or
as a subprocess) on a free port, and the environment such a process gets."""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import uvicorn
from fastapi import FastAPI

from app.cli import Server
from app.main import create_app
from app.settings import Settings
from tests.support.serving import ServiceProcess, free_port, wait_healthy

ROOT = Path(__file__).resolve().parents[2]
__all__ = ["ROOT", "free_port", "make_app", "server_env", "subprocess_server",
           "threaded_server", "wait_healthy"]
#: The settings tests start from: the environment of whoever runs them does not leak in.
BASE: dict[str, Any] = {"api_keys": [], "demo_map": True, "host": "127.0.0.1", "port": 8000,
                        "state_path": ""}


def make_app(**overrides: Any) -> FastAPI:
    return create_app(Settings(**{**BASE, **overrides}))



@contextlib.contextmanager
def threaded_server(app: FastAPI) -> Iterator[str]:
    """uvicorn serving `app` in a thread of this process (so the test can reach its state)."""
    port = free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning")
    server = Server(config, app)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(url)
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=15)


def server_env(**env: str) -> dict[str, str]:
    """This environment without AGV_* settings, plus `env`."""
    base = {k: v for k, v in os.environ.items() if not k.startswith("AGV_")}
    venv_bin = str(ROOT / ".venv" / "bin")
    base["PATH"] = venv_bin + os.pathsep + base.get("PATH", "")
    base.update(env)
    return base


@contextlib.contextmanager
def subprocess_server(cmd: list[str], port: int, env: dict[str, str],
                      timeout: float = 30.0) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """`cmd` as a process with exactly `env` (its output shown if it fails to start)."""
    with ServiceProcess(cmd, port=port, base_env=env) as service:
        try:
            url = service.wait(timeout)
        except RuntimeError as exc:
            pytest.fail(f"{' '.join(cmd)} did not come up: {exc}")
        yield url, service.proc
