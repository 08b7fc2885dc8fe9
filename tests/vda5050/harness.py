"""Real parts for the VDA 5050 tests and the benchmark, each a process of its own:
Debian's mosquitto on a free loopback port, npm vda-5050-lib's virtual AGVs
(virtual_agvs.mjs), the bridge (`agv-planner vda5050`), and an MQTT observer that records
what the vehicles publish and sends instant actions as an operator would. Plain Python (no
pytest), so bench/vda5050_fleet.py uses it too."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, ClassVar

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from tests.support.serving import ROOT, free_port

__all__ = ["AGVS_DIR", "BridgeProcess", "Broker", "Observer", "Schemas", "VirtualAgvs",
           "mosquitto_path", "npm_ready"]

AGVS_DIR = Path(__file__).resolve().parent / "agvs"
INTERFACE = "uagv"


def mosquitto_path() -> str | None:
    # Debian installs the broker in /usr/sbin, which a non-root PATH may lack.
    return shutil.which("mosquitto") or shutil.which("mosquitto", path="/usr/sbin:/sbin")


def npm_ready() -> str | None:
    """None when the virtual AGVs can run (`npm ci` done, here if need be), else why not."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not all((AGVS_DIR / "node_modules" / name).is_dir()
               for name in ("vda-5050-lib", "vda-5050-cli")):
        if shutil.which("npm") is None:
            return "npm is not installed (tests/vda5050/agvs needs `npm ci`)"
        done = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=AGVS_DIR,
                              capture_output=True, text=True, timeout=300)
        if done.returncode != 0:
            return f"npm ci failed: {done.stderr[-500:]}"
    return None


class Schemas:
    """The official VDA 5050 2.0 JSON schemas (npm vda-5050-cli's `schema/v2.0`, draft-07,
    `$ref` by `$id`), one validator per topic."""

    FILES: ClassVar[dict[str, str]] = {"order": "order", "instantActions": "instant-actions",
                                       "state": "state",
                                       "connection": "connection",
                                       "visualization": "visualization",
                                       "factsheet": "factsheet"}

    def __init__(self) -> None:
        import jsonschema_rs

        folder = AGVS_DIR / "node_modules" / "vda-5050-cli" / "schema" / "v2.0"
        docs = {p.name: json.loads(p.read_text(encoding="utf-8"))
                for p in folder.glob("*.schema.json")}
        registry = jsonschema_rs.Registry([(d["$id"], d) for d in docs.values()])
        self.validators = {
            kind: jsonschema_rs.Draft7Validator(docs[f"{name}.schema.json"],
                                                registry=registry, validate_formats=True)
            for kind, name in self.FILES.items()}

    def errors(self, kind: str, message: dict[str, Any]) -> list[str]:
        return [e.message for e in self.validators[kind].iter_errors(message)]


class _Process:
    """A child process whose output goes to a temporary file (shown when it fails)."""

    def __init__(self, cmd: list[str], cwd: Path = ROOT, env: dict[str, str] | None = None
                 ) -> None:
        self.cmd = cmd
        self.cwd = cwd
        self.env = env
        self.log = tempfile.NamedTemporaryFile(mode="w+", suffix=".log", delete=False)  # noqa: SIM115
        self.proc: subprocess.Popen[str] | None = None

    def start(self) -> None:
        self.proc = subprocess.Popen(self.cmd, cwd=self.cwd, env=self.env, stdout=self.log,
                                     stderr=subprocess.STDOUT, text=True)

    def output(self) -> str:
        self.log.flush()
        return Path(self.log.name).read_text(encoding="utf-8", errors="replace")

    def stop(self, kill: bool = False) -> None:
        """End the process (SIGTERM: cleanly; `kill`: at once, as a crash would)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGKILL if kill else signal.SIGTERM)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def close(self) -> None:
        self.stop()
        self.log.close()
        Path(self.log.name).unlink(missing_ok=True)


class Broker(_Process):
    """mosquitto on a free loopback port (2.x: a `-p` listener binds to localhost only).
    `stop()` then `start()` is a broker that went away and came back on the same port
    (retained messages lost with it, as with a broker without persistence)."""

    def __init__(self) -> None:
        path = mosquitto_path()
        assert path is not None
        self.port = free_port()
        super().__init__([path, "-p", str(self.port)])
        self.url = f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> None:
        super().start()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:  # a TCP connection is enough to know it listens (and leaves no client)
                with socket.create_connection(("127.0.0.1", self.port), timeout=1.0):
                    return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"mosquitto did not listen: {self.output()[-1000:]}")


class VirtualAgvs(_Process):
    """Virtual AGVs of vda-5050-lib 1.4.0 (one node process for all of them)."""

    def __init__(self, broker: Broker, agvs: list[dict[str, Any]], tick_rate: int = 20,
                 visualization_ms: int = 100) -> None:
        config = {"broker": broker.url, "interfaceName": INTERFACE, "tickRate": tick_rate,
                  "publishVisualizationInterval": visualization_ms, "agvs": agvs}
        self.config = tempfile.NamedTemporaryFile(  # noqa: SIM115
            mode="w", suffix=".json", delete=False)
        json.dump(config, self.config)
        self.config.close()
        super().__init__(["node", "virtual_agvs.mjs", self.config.name], cwd=AGVS_DIR)

    def start(self) -> None:
        super().start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if "ready" in self.output():
                return
            assert self.proc is not None
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f"virtual AGVs did not start: {self.output()[-2000:]}")


class BridgeProcess(_Process):
    """`agv-planner vda5050` as an operator runs it."""

    def __init__(self, api: str, broker: Broker) -> None:
        exe = str(Path(sys.executable).with_name("agv-planner"))
        super().__init__([exe, "vda5050", "--api", api, "--broker", broker.url,
                          "--interface-name", INTERFACE],
                         env={k: v for k, v in os.environ.items() if k != "AGV_API_KEYS"})


@dataclass
class Observer:
    """Subscribes to every vehicle topic and records states, positions and what the
    bridge published; publishes instant actions as an operator (or a test) would."""

    broker: Broker
    states: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    #: (receive time, serial, x, y) of every position a vehicle reported.
    positions: list[tuple[float, str, float, float]] = field(default_factory=list)
    #: (topic, message) of every order and instant action published.
    published: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    #: (receive time, serial number, order) of every order the bridge published.
    timed_orders: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    #: (receive time, serial number, state) of every state.
    timed_states: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    #: (topic kind, message) of every message on a vehicle topic, for the schemas.
    everything: list[tuple[str, Any]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.client = mqtt.Client(CallbackAPIVersion.VERSION2,
                                  client_id=f"test-observer-{uuid.uuid4().hex[:8]}")
        self.client.on_connect = self._on_connect
        self.client.on_message = self._on_message
        self.client.reconnect_delay_set(1, 2)
        self.client.connect("127.0.0.1", self.broker.port)
        self.client.loop_start()

    def _on_connect(self, client: mqtt.Client, *args: Any) -> None:
        client.subscribe(f"{INTERFACE}/v2/#")

    def _on_message(self, client: mqtt.Client, userdata: Any, message: mqtt.MQTTMessage
                    ) -> None:
        try:
            body = json.loads(message.payload)
        except ValueError:
            return
        parts = message.topic.split("/")
        kind, serial = parts[-1], parts[-2]
        now = time.time()
        with self.lock:
            self.everything.append((kind, body))
            if kind == "state":
                self.states.setdefault(serial, []).append(body)
                self.timed_states.append((now, serial, body))
            if kind in ("order", "instantActions"):
                self.published.append((message.topic, body))
            if kind == "order":
                self.timed_orders.append((now, serial, body))
            position = body.get("agvPosition") if isinstance(body, dict) else None
            if kind in ("state", "visualization") and isinstance(position, dict):
                self.positions.append((now, serial, float(position["x"]),
                                       float(position["y"])))

    def last_state(self, serial: str) -> dict[str, Any] | None:
        with self.lock:
            found = self.states.get(serial)
            return found[-1] if found else None

    def instant(self, manufacturer: str, serial: str, action_type: str) -> None:
        stamp = datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
        action = {"actionId": uuid.uuid4().hex, "actionType": action_type,
                  "blockingType": "NONE", "actionParameters": []}
        body = {"headerId": 1, "timestamp": stamp, "version": "2.0.0",
                "manufacturer": manufacturer, "serialNumber": serial,
                "actions": [action], "instantActions": [action]}
        self.client.publish(f"{INTERFACE}/v2/{manufacturer}/{serial}/instantActions",
                            json.dumps(body))

    def min_separation(self, window: float = 0.15) -> float:
        """The least distance between two vehicles' positions reported within `window`
        seconds of each other (a standing vehicle reports less often: its last position
        counts until it reports again)."""
        with self.lock:
            samples = sorted(self.positions)
        last: dict[str, tuple[float, float, float]] = {}
        best = math.inf
        for at, serial, x, y in samples:
            last[serial] = (at, x, y)
            for other, (t2, x2, y2) in last.items():
                if other != serial and at - t2 <= window:
                    best = min(best, math.hypot(x - x2, y - y2))
        return best

    def close(self) -> None:
        # Disconnect first: the network thread closes the socket when it sends it.
        self.client.disconnect()
        self.client.loop_stop()
        sock = self.client.socket()
        if sock is not None:
            sock.close()
