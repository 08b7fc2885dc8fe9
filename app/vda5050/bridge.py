"""`agv-planner vda5050`: the master-control bridge between the service (its REST API,
through the typed client, and its event streams) and VDA 5050 2.0 vehicles on an MQTT
broker (paho-mqtt).

The main thread (`Bridge.run`) takes what the broker's network thread and the
event-stream threads put on one queue and hands each item to its vehicle's worker: one
thread per vehicle does everything for that vehicle, in order (its states, its releases,
its reports), so a vehicle's state and its release are never handled at the same time and
a vehicle needs no lock, while one vehicle's requests never wait for another's. Every few
seconds the main thread also looks again at every map (new maps and bindings are served
without a restart) and has every bound vehicle ask for its next order update — a safety
net for an event that was missed while the service or a stream was away.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

import httpx
import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from app.client import AgvClient, ApiError
from app.vda5050 import messages as msg
from app.vda5050.vehicle import FIRST_STATE_WAIT, NoRoute, Vehicle

__all__ = ["Bridge", "BridgeConfig", "parse_broker"]

log = logging.getLogger("agv.vda5050")

#: Seconds between two looks at every map and binding (new ones served within that), two
#: asks for every bound vehicle's next update (the safety net: events do it at once; a
#: short interval would keep the one worker busy while releases wait), and two heartbeats
#: of a bridge-driven map's clock.
RESCAN_EVERY = 2.0
SYNC_EVERY = 10.0
CLOCK_EVERY = 1.0
#: Events that may change what a vehicle should have: its route's release or horizon (a
#: new route or a re-plan, a release, a cut). Re-timings move times only, which an order
#: does not carry: they would cost one request each for nothing.
ORDER_EVENTS = {"route.committed", "route.advanced", "route.released"}


@dataclass(frozen=True, slots=True)
class BridgeConfig:
    api: str
    broker: str
    interface_name: str = "uagv"
    api_key: str | None = None


def parse_broker(url: str) -> tuple[str, int]:
    """(host, port) of `mqtt://HOST:PORT` (port 1883 when absent)."""
    parts = urlsplit(url if "://" in url else f"mqtt://{url}")
    if parts.scheme not in ("mqtt", "tcp") or not parts.hostname:
        raise ValueError(f"--broker must be mqtt://HOST:PORT, not {url!r}")
    return parts.hostname, parts.port or 1883


class _Worker:
    """One vehicle's thread: runs what is submitted for it, in order. A sync asked for
    while one is already waiting is the same sync (a burst of releases costs one
    request)."""

    def __init__(self, bridge: Bridge, vehicle: Vehicle) -> None:
        self.bridge = bridge
        self.vehicle = vehicle
        self.jobs: queue.Queue[tuple[Any, tuple[Any, ...]] | None] = queue.Queue()
        self.sync_pending = False
        self.thread = threading.Thread(target=self._run, daemon=True,
                                       name=f"vehicle-{vehicle.serial}")
        self.thread.start()

    def submit(self, work: Any, *args: Any) -> None:
        self.jobs.put((work, args))

    def request_sync(self) -> None:
        if not self.sync_pending:
            self.sync_pending = True
            self.submit(self._sync)

    def _sync(self) -> None:
        self.sync_pending = False  # a release from now on asks again
        self.vehicle.sync(self.bridge)

    def _run(self) -> None:
        while (job := self.jobs.get()) is not None:
            work, args = job
            self.bridge._guard(work, *args)

    def close(self) -> None:
        self.jobs.put(None)


class Bridge:
    """Drives every AGV bound to a VDA 5050 vehicle, on every map of the service."""

    def __init__(self, config: BridgeConfig) -> None:
        self.config = config
        #: The service's base URLs (several where several instances run): the bridge uses
        #: one and moves on to the next when it cannot reach it.
        self.urls = [u.strip() for u in config.api.split(",") if u.strip()]
        self.url_index = 0
        self.api = AgvClient(self.urls[0], api_key=config.api_key, timeout=10.0)
        self.inbox: queue.Queue[tuple[Any, ...]] = queue.Queue()
        self.vehicles: dict[tuple[str, str], Vehicle] = {}  # (manufacturer, serial)
        self.workers: dict[tuple[str, str], _Worker] = {}
        self._url_lock = threading.Lock()
        self._url_moved = 0.0
        self.streams: dict[str, threading.Thread] = {}
        #: Every vehicle's last connection state, bound or not: the retained message comes
        #: once, maybe before the binding does.
        self.connections: dict[tuple[str, str], str] = {}
        self.stopping = threading.Event()
        self._headers: dict[tuple[str, str, str], int] = {}
        # Header ids go on from the start time, so a restarted bridge's ids are later ones.
        self._first_header = int(time.time()) % 2**31
        self.mqtt = mqtt.Client(CallbackAPIVersion.VERSION2,
                                client_id=f"agv-planner-bridge-{os.getpid()}")
        self.mqtt.reconnect_delay_set(min_delay=1, max_delay=2)  # whole seconds only
        self.mqtt.on_connect = self._on_connect
        self.mqtt.on_message = self._on_message
        self.mqtt.on_disconnect = self._on_disconnect

    # -- the Port a Vehicle uses ----------------------------------------------------------
    def now(self) -> float:
        return time.time()

    def header_id(self, vehicle: Vehicle, kind: str) -> int:
        key = (vehicle.manufacturer, vehicle.serial, kind)
        self._headers[key] = self._headers.get(key, self._first_header) + 1
        return self._headers[key] % 2**32

    def publish(self, vehicle: Vehicle, kind: str, message: dict[str, Any]) -> bool:
        info = self.mqtt.publish(msg.topic(self.config.interface_name, vehicle.manufacturer,
                                           vehicle.serial, kind), json.dumps(message), qos=0)
        if info.rc != mqtt.MQTT_ERR_SUCCESS:
            # The vehicle's next state (stateRequest on reconnect) shows what it lacks.
            log.warning("%s to %s/%s not sent (broker away, rc %d)", kind,
                        vehicle.manufacturer, vehicle.serial, info.rc)
            return False
        return True

    def get_order(self, vehicle: Vehicle, after: int | None) -> dict[str, Any] | None:
        try:
            order = self.api.get_route_order(vehicle.map_id, vehicle.agv_id, after,)
        except ApiError as exc:
            if exc.status == 404:
                raise NoRoute(str(exc)) from exc
            raise
        return None if order is None else order.model_dump(mode="json")

    def get_route(self, vehicle: Vehicle) -> dict[str, Any] | None:
        try:
            return self.api.get_route(vehicle.map_id, vehicle.agv_id).model_dump(mode="json")
        except ApiError as exc:
            if exc.status == 404:
                return None
            raise

    def report_progress(self, vehicle: Vehicle, node: str, time: float, step: int,
                        heading: float | None = None) -> bool:
        try:
            self.api.report_progress(vehicle.map_id, vehicle.agv_id, node, time, step,
                                     heading)
        except ApiError as exc:  # e.g. a step reported before a restart: nothing to redo
            log.warning("progress of %s at node %s (step %d) refused: %s", vehicle.agv_id,
                        node, step, exc)
            return False
        log.info("%s reached node %s (step %d) at %s", vehicle.agv_id, node, step,
                 msg.readable_time(time))
        return True

    def report_delay(self, vehicle: Vehicle, until: float | None) -> None:
        try:
            self.api.report_delay(vehicle.map_id, vehicle.agv_id, until)
        except ApiError as exc:
            log.warning("delay of %s refused: %s", vehicle.agv_id, exc)

    def patch(self, vehicle: Vehicle, fields: dict[str, Any]) -> None:
        try:
            self.api.update_agv(vehicle.map_id, vehicle.agv_id, **fields)
        except ApiError as exc:
            log.warning("PATCH of %s refused: %s", vehicle.agv_id, exc)

    # -- MQTT callbacks (the network thread: only queue) -----------------------------------
    def _on_connect(self, client: mqtt.Client, userdata: Any, flags: Any, reason: Any,
                    properties: Any) -> None:
        if reason.is_failure:
            log.warning("broker refused the connection: %s", reason)
            return
        base = f"{self.config.interface_name}/v2/+/+"
        client.subscribe([(f"{base}/state", 0), (f"{base}/connection", 0)])
        self.inbox.put(("connected",))

    def _on_disconnect(self, client: mqtt.Client, userdata: Any, flags: Any, reason: Any,
                       properties: Any) -> None:
        if not self.stopping.is_set():
            log.warning("broker connection lost (%s): reconnecting", reason)

    def _on_message(self, client: mqtt.Client, userdata: Any,
                    message: mqtt.MQTTMessage) -> None:
        self.inbox.put(("mqtt", message.topic, message.payload, time.time()))

    # -- the work ---------------------------------------------------------------------------
    def run(self) -> None:
        host, port = parse_broker(self.config.broker)
        self.mqtt.connect_async(host, port, keepalive=5)
        self.mqtt.loop_start()
        log.info("bridge: API %s, broker %s:%d, interface %s", self.config.api, host, port,
                 self.config.interface_name)
        next_scan = next_clock = next_sync = 0.0
        try:
            while not self.stopping.is_set():
                now = time.time()
                if now >= next_scan:
                    next_scan = now + RESCAN_EVERY
                    self._guard(self._rescan, now >= next_sync)
                    if now >= next_sync:
                        next_sync = now + SYNC_EVERY
                if now >= next_clock:
                    next_clock = now + CLOCK_EVERY
                    self._guard(self._heartbeat)
                try:
                    item = self.inbox.get(timeout=0.2)
                except queue.Empty:
                    continue
                self._guard(self._handle, item)
        finally:
            for worker in self.workers.values():
                worker.close()
            for worker in self.workers.values():
                worker.thread.join(timeout=5)
            self.mqtt.disconnect()
            self.mqtt.loop_stop()
            self.api.close()

    def stop(self) -> None:
        self.stopping.set()

    def _guard(self, work: Any, *args: Any) -> None:
        """The service or the broker away must not end the bridge: log and go on."""
        try:
            work(*args)
        except httpx.TransportError as exc:
            self._next_url(exc)
        except (httpx.HTTPError, ApiError) as exc:
            log.warning("service unavailable (%s): will try again", exc)

    def _next_url(self, exc: Exception) -> None:
        """The service could not be reached: the next base URL, if there are several (once
        a second at most: every worker may find it unreachable at the same moment)."""
        if len(self.urls) == 1:
            log.warning("service %s unreachable (%s): will try again", self.urls[0], exc)
            return
        with self._url_lock:
            if time.time() - self._url_moved < 1.0:
                return
            self._url_moved = time.time()
            self.url_index = (self.url_index + 1) % len(self.urls)
            log.warning("service unreachable (%s): trying %s", exc,
                        self.urls[self.url_index])
            # The old client is left to the collector: a worker may be using it now.
            self.api = AgvClient(self.urls[self.url_index], api_key=self.config.api_key,
                                 timeout=10.0)

    def _handle(self, item: tuple[Any, ...]) -> None:
        if item[0] == "mqtt":
            self._on_vehicle_message(item[1], item[2], item[3])
        elif item[0] == "event":
            _, map_id, agv_id = item
            for key, vehicle in self.vehicles.items():
                if vehicle.map_id == map_id and agv_id in (None, vehicle.agv_id):
                    self.workers[key].request_sync()
        elif item[0] == "stop":
            _, map_id, agv_id = item
            for key, vehicle in self.vehicles.items():
                if (vehicle.map_id, vehicle.agv_id) == (map_id, agv_id):
                    self.workers[key].submit(vehicle.stop_now, self)
        elif item[0] == "connected":
            log.info("connected to the broker: asking every vehicle for its state")
            for key, vehicle in self.vehicles.items():
                self.workers[key].submit(vehicle.request_state, self)

    def _on_vehicle_message(self, name: str, payload: bytes, received: float) -> None:
        found = msg.parse_topic(name, self.config.interface_name)
        if found is None:
            return
        try:
            body = json.loads(payload)
        except ValueError:
            log.warning("%s: not JSON, ignored", name)
            return
        if not isinstance(body, dict):
            return
        if found[2] == "connection" and isinstance(body.get("connectionState"), str):
            self.connections[found[:2]] = body["connectionState"]
        vehicle = self.vehicles.get(found[:2])
        if vehicle is None:
            return  # not bound (yet): the next rescan may bind it
        worker = self.workers[found[:2]]
        if found[2] == "state":
            worker.submit(vehicle.on_state, self, body, received)
        elif found[2] == "connection" and isinstance(body.get("connectionState"), str):
            worker.submit(vehicle.on_connection, self, body["connectionState"])

    def _rescan(self, sync_all: bool) -> None:
        """Every map, every binding: new ones get a vehicle (and an event stream), gone
        ones are dropped; with `sync_all`, every vehicle is asked for its next update."""
        bound: dict[tuple[str, str], tuple[str, str]] = {}
        maps = [m.id for m in self.api.list_maps()]
        for map_id in maps:
            for agv in self.api.list_agvs(map_id):
                if agv.vda5050 is not None:
                    key = (agv.vda5050.manufacturer, agv.vda5050.serial_number)
                    bound[key] = (map_id, agv.agv_id)
        for key in list(self.vehicles):
            vehicle = self.vehicles[key]
            if bound.get(key) != (vehicle.map_id, vehicle.agv_id):
                log.info("%s/%s is no longer bound to %s", *key, vehicle.agv_id)
                del self.vehicles[key]
                self.workers.pop(key).close()
        new = []
        for key, (map_id, agv_id) in bound.items():
            if key not in self.vehicles:
                vehicle = Vehicle(map_id, agv_id, *key,
                                  waiting_until=time.time() + FIRST_STATE_WAIT)
                self.vehicles[key] = vehicle
                worker = self.workers[key] = _Worker(self, vehicle)
                log.info("%s on map %s is vehicle %s/%s", agv_id, map_id, *key)
                if key in self.connections:
                    worker.submit(vehicle.on_connection, self, self.connections[key])
                # Nothing is sent before we know what it has.
                worker.submit(vehicle.request_state, self)
                new.append(key)
            if map_id not in self.streams or not self.streams[map_id].is_alive():
                self._follow(map_id)
        for key in list(self.vehicles) if sync_all else new:
            self.workers[key].request_sync()

    def _heartbeat(self) -> None:
        """The clock of every map with bound vehicles moves by the bridge's own clock
        (a vehicle's may be off; the service never moves a clock back)."""
        now = time.time()
        for map_id in {v.map_id for v in self.vehicles.values()}:
            self.api.advance_clock(map_id, now)

    def _follow(self, map_id: str) -> None:
        thread = threading.Thread(target=self._stream, args=(map_id,), daemon=True,
                                  name=f"events-{map_id}")
        self.streams[map_id] = thread
        thread.start()

    def _stream(self, map_id: str) -> None:
        """One map's events, as queue items naming the AGV whose order may have changed.
        Its own client: a stream holds its connection for as long as it runs."""
        last: int | None = None
        while not self.stopping.is_set():
            # The base URL the bridge uses now (it moves on when one cannot be reached).
            with AgvClient(self.urls[self.url_index], api_key=self.config.api_key) as api:
                try:
                    for event in api.stream_events(map_id, last, timeout=30.0):
                        last = event.id if event.id is not None else last
                        if event.type in ORDER_EVENTS:
                            data = event.data if isinstance(event.data, dict) else {}
                            if event.type == "route.released" and data.get("stop_now"):
                                self.inbox.put(("stop", map_id, data.get("agv_id")))
                            self.inbox.put(("event", map_id, data.get("agv_id")))
                        elif event.type == "reset":
                            self.inbox.put(("event", map_id, None))
                except ApiError as exc:
                    if exc.status == 404:
                        return  # the map is gone
                    time.sleep(1.0)
                except httpx.HTTPError:
                    time.sleep(1.0)  # the service is away or the stream timed out
