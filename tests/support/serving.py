"""Running the service for tests and benchmarks: a free port, a uvicorn process, waiting
until `/healthz` answers. Plain Python (no pytest), so `bench/http_bench.py` uses it too."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import httpx

__all__ = ["ROOT", "ServiceProcess", "free_port", "wait_healthy"]

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_healthy(url: str, timeout: float = 30.0,
                 proc: subprocess.Popen[Any] | None = None) -> None:
    """Return once `url/healthz` answers 200; RuntimeError if `proc` exits or time runs out."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the server exited with {proc.returncode}")
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"{url}/healthz", timeout=1.0).status_code == 200:
                return
        time.sleep(0.05)
    raise RuntimeError(f"{url}/healthz did not answer within {timeout} s")


class ServiceProcess:
    """The service in a process of its own, started at once; `wait()` blocks until it
    answers and returns its URL, `stop()` ends it. By default `uvicorn app.main:app` with
    `base_env` (default: this environment minus AGV_API_KEYS) plus `env`; its output goes
    to a temporary file that a failure to start shows."""

    def __init__(self, cmd: list[str] | None = None, env: dict[str, str] | None = None,
                 port: int | None = None, base_env: dict[str, str] | None = None) -> None:
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        if cmd is None:
            cmd = [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
                   "--port", str(self.port), "--log-level", "warning",
                   "--timeout-graceful-shutdown", "1"]
        if base_env is None:
            base_env = {k: v for k, v in os.environ.items() if k != "AGV_API_KEYS"}
        full_env = base_env | (env or {})
        self._log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 (closed by stop())
        self.proc = subprocess.Popen(cmd, cwd=ROOT, env=full_env, stdout=self._log,
                                     stderr=subprocess.STDOUT, text=True)

    def wait(self, timeout: float = 30.0) -> str:
        try:
            wait_healthy(self.url, timeout, self.proc)
        except RuntimeError as exc:
            self._log.seek(0)
            raise RuntimeError(f"{exc}; its output: {self._log.read()[-2000:]}") from None
        return self.url

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()

    def __enter__(self) -> ServiceProcess:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
