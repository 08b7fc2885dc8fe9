"""A real PostgreSQL server for the tests: Debian's binaries (`apt-get install postgresql`,
as .ci/run does), `initdb` into a temporary directory and `postgres` on a free loopback
port. Both refuse to run as root, so as root they run as the `postgres` user (runuser) in
a directory that user owns. A test gets a database of its own (`PgServer.database`)."""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import signal
import subprocess
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import psycopg
import pytest

from tests.support.serving import free_port

__all__ = ["PgServer", "pg_bin", "running_postgres"]


def pg_bin() -> Path | None:
    """The newest installed PostgreSQL's bin directory (not on PATH in Debian)."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"),
                   key=lambda p: int(Path(p).parts[-3]) if Path(p).parts[-3].isdigit() else 0)
    if found:
        return Path(found[-1]).parent
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb else None


class PgServer:
    def __init__(self, bindir: Path, root: Path, port: int) -> None:
        self.bindir = bindir
        self.root = root
        self.data = root / "data"
        self.port = port
        self.proc: subprocess.Popen[bytes] | None = None
        self._as_root = os.geteuid() == 0

    def _cmd(self, *args: str) -> list[str]:
        return (["runuser", "-u", "postgres", "--"] if self._as_root else []) + list(args)

    def init(self) -> None:
        if self._as_root:
            shutil.chown(self.root, "postgres", "postgres")
        subprocess.run(self._cmd(str(self.bindir / "initdb"), "-D", str(self.data), "-A",
                                 "trust", "-U", "postgres", "--no-sync", "-E", "UTF8"),
                       check=True, capture_output=True, timeout=120)

    def start(self) -> None:
        # Signals go to the postmaster by its pid file (runuser may stand in between).
        with open(self.root / "server.log", "ab") as log:
            self.proc = subprocess.Popen(
                self._cmd(str(self.bindir / "postgres"), "-D", str(self.data),
                          "-p", str(self.port), "-h", "127.0.0.1", "-k", str(self.root),
                          "-c", "max_connections=100", "-c", "shared_buffers=16MB",
                          "-c", "synchronous_commit=on"),
                stdout=log, stderr=log, start_new_session=True)
        deadline = time.monotonic() + 60
        while True:
            try:
                psycopg.connect(self.url("postgres"), connect_timeout=2).close()
                return
            except psycopg.OperationalError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    text = (self.root / "server.log").read_text(errors="replace")[-2000:]
                    raise RuntimeError(f"postgres did not start:\n{text}") from None
                time.sleep(0.1)

    def _postmaster_pid(self) -> int | None:
        try:
            return int((self.data / "postmaster.pid").read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def stop(self, how: signal.Signals = signal.SIGINT) -> None:
        """SIGINT: a fast shutdown (every session ended); SIGKILL: a crash."""
        pid = self._postmaster_pid()
        if pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, how)
        if self.proc is not None:
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        if how == signal.SIGKILL:  # its children (backends) may outlive it a moment
            deadline = time.monotonic() + 10
            while (self.data / "postmaster.pid").exists() and time.monotonic() < deadline:
                time.sleep(0.1)
                with contextlib.suppress(OSError):
                    (self.data / "postmaster.pid").unlink()

    def url(self, db: str) -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/{db}"

    def database(self) -> str:
        """A new, empty database: its URL."""
        name = f"t_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url("postgres"), autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {name}".encode())
        return self.url(name)


@contextlib.contextmanager
def running_postgres() -> Iterator[PgServer]:
    bindir = pg_bin()
    if bindir is None:
        pytest.skip("PostgreSQL is not installed (/usr/lib/postgresql/*/bin/initdb): "
                    "`apt-get install postgresql` (.ci/run does, as root)")
    if os.geteuid() == 0 and shutil.which("runuser") is None:
        pytest.skip("running as root without runuser: postgres refuses to run as root")
    # Not under pytest's tmp dir: that is root's alone, and postgres must reach its own.
    root = Path(tempfile.mkdtemp(prefix="agv-pg-"))
    server = PgServer(bindir, root, free_port())
    try:
        server.init()
        server.start()
        yield server
    finally:
        server.stop()
        shutil.rmtree(root, ignore_errors=True)
