"""The Dockerfile: python:3.11-slim, the package installed, a non-root user, one worker, a
HEALTHCHECK in Python; and its exact CMD, started here outside Docker, answers /healthz
(as does the HEALTHCHECK command itself)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from tests.support.apps import ROOT, free_port, server_env, subprocess_server

DOCKERFILE = (ROOT / "Dockerfile").read_text()


def instruction(name: str) -> str:
    """The (last) instruction `name`, continuation lines joined."""
    joined = re.sub(r"\\\n\s*", " ", DOCKERFILE)
    found = [line.split(None, 1)[1] for line in joined.splitlines()
             if line.strip() and line.split(None, 1)[0] == name]
    assert found, f"no {name} in the Dockerfile"
    return found[-1].strip()


def exec_form(text: str) -> list[str]:
    value = json.loads(text)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value)
    return value


def test_image_shape() -> None:
    assert instruction("FROM") == "python:3.11-slim"
    assert "pip install ." in instruction("RUN")
    user = instruction("USER")
    assert user not in ("root", "0")
    assert "useradd" in instruction("RUN") and user in instruction("RUN")
    cmd = exec_form(instruction("CMD"))
    assert cmd[:2] == ["agv-planner", "serve"] and "--workers" not in cmd
    assert "curl" not in instruction("HEALTHCHECK")


def test_cmd_runs_and_the_healthcheck_passes() -> None:
    cmd = exec_form(instruction("CMD"))
    healthcheck = instruction("HEALTHCHECK")
    check = exec_form(healthcheck[healthcheck.index("CMD") + 3:].strip())
    assert check[0] == "python"
    port = free_port()
    # Outside Docker: the image's ENV, but on a free loopback port.
    env = server_env(AGV_HOST="127.0.0.1", AGV_PORT=str(port))
    with subprocess_server(cmd, port, env) as (url, _):
        import httpx

        assert httpx.get(f"{url}/healthz").json()["status"] == "ok"
        assert httpx.get(f"{url}/v1/maps/paper-8x8").status_code == 200
        probe = subprocess.run([sys.executable, *check[1:]], env=env, timeout=30,
                               capture_output=True, text=True)
        assert probe.returncode == 0, probe.stderr
    down = subprocess.run([sys.executable, *check[1:]], env=env, timeout=30,
                          capture_output=True, text=True)
    assert down.returncode != 0  # and it fails when nothing answers


@pytest.mark.parametrize("launcher", ["serve", "uvicorn"])
def test_shutdown_ends_open_event_streams(launcher: str) -> None:
    """SIGTERM with an event stream open: the stream ends and the process exits at once
    (uvicorn waits for open connections, and an event stream never ends by itself)."""
    import threading
    import time

    import httpx

    port = free_port()
    env = server_env(AGV_HOST="127.0.0.1", AGV_PORT=str(port), AGV_LOG_LEVEL="warning")
    cmd = (["agv-planner", "serve"] if launcher == "serve" else
           [sys.executable, "-m", "uvicorn", "app.main:app", "--port", str(port)])
    with subprocess_server(cmd, port, env) as (url, proc):
        lines: list[str] = []
        opened = threading.Event()

        def read() -> None:
            with httpx.stream("GET", f"{url}/v1/maps/paper-8x8/events", timeout=30) as r:
                for line in r.iter_lines():
                    lines.append(line)
                    opened.set()
            lines.append("<end>")

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        assert opened.wait(10)
        started = time.monotonic()
        proc.terminate()
        proc.wait(timeout=8)
        reader.join(timeout=5)
        assert time.monotonic() - started < 5
        assert lines[-1] == "<end>"
