"""One bound vehicle as the bridge drives it: what it was sent, what it reported, what it
still lacks. The decisions live here, the wire and the API behind a `Port` (bridge.py has
the real one; the unit tests a recording one), so every rule of the mapping is testable
without a broker.

The rules (api-contract.md, third wave, "VDA 5050 over MQTT"):

- Orders are the order endpoint's answers, published as they come: update 0 of a new
  route, then `?after_update=N` until it answers 204. The service remembers every update,
  so asking again after a restart gives the same content: an update id is never sent
  twice with different content.
- Only a state of the current `orderId` is a report, and only when `lastNodeSequenceId`
  moved on: a duplicate, an older state or a state of another order releases nothing.
- A vehicle that shows an older update than we sent (a message lost while the broker was
  away, a vehicle that restarted) gets the missing updates again, in order (each stitches
  onto the one before it).
- A vehicle that still holds another order's nodes when a new route is due gets
  `cancelOrder` first (a new `orderId` is otherwise taken as a stitching update, which a
  new order from sequence id 0 is not).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Protocol

from app.vda5050 import messages as msg

__all__ = ["NoRoute", "Port", "Vehicle"]

log = logging.getLogger("agv.vda5050")

#: Seconds between two re-sends of what a vehicle lacks (its states may come often).
RESEND_EVERY = 1.0
#: Seconds to wait for a vehicle's first state before sending it anything.
FIRST_STATE_WAIT = 3.0


class NoRoute(Exception):
    """The AGV has no route (or the update asked for was never sent)."""


class Port(Protocol):
    """What a vehicle needs of the world: the API (the typed client) and the broker."""

    def now(self) -> float: ...

    def publish(self, vehicle: Vehicle, kind: str, message: dict[str, Any]) -> bool: ...

    def header_id(self, vehicle: Vehicle, kind: str) -> int: ...

    def get_order(self, vehicle: Vehicle, after: int | None) -> dict[str, Any] | None:
        """The order endpoint's answer (None: 204); NoRoute for a 404."""

    def get_route(self, vehicle: Vehicle) -> dict[str, Any] | None: ...

    def report_progress(self, vehicle: Vehicle, node: str, time: float, step: int,
                        heading: float | None = None) -> bool:
        """True when the service took it; `heading` as the vehicle reports it."""

    def report_delay(self, vehicle: Vehicle, until: float | None) -> None: ...

    def patch(self, vehicle: Vehicle, fields: dict[str, Any]) -> None: ...


@dataclass
class Vehicle:
    map_id: str
    agv_id: str
    manufacturer: str
    serial: str
    #: The current route's orderId, and every update of it published (index = update id).
    order_id: str | None = None
    sent: list[dict[str, Any]] = field(default_factory=list)
    #: Header ids of the order messages we sent (rejections reference them).
    order_headers: set[int] = field(default_factory=set)
    seen_rejections: set[tuple[int, str]] = field(default_factory=set)
    #: The last lastNodeSequenceId reported for order_id, and that report's time.
    reported_sequence: int = -1
    last_report: float = float("-inf")
    #: A sequence id the service refused or that is not ours: not reported again.
    refused_sequence: int | None = None
    #: Why it stands (a breakdown reported to the service), None when it drives.
    broken: str | None = None
    state: dict[str, Any] | None = None
    connection: str | None = None
    #: cancelOrder sent for another order's leftovers: the new order waits for it.
    cancelling: bool = False
    resent_at: float = float("-inf")
    #: Until when it waits for a first state (sent nothing before it knows what it has).
    waiting_until: float | None = None

    @property
    def key(self) -> tuple[str, str]:
        return self.manufacturer, self.serial

    @property
    def update_id(self) -> int:
        return len(self.sent) - 1

    # -- orders: service -> vehicle -----------------------------------------------------
    def sync(self, port: Port) -> None:
        """Publish what the service has for the vehicle and it was not sent yet."""
        if self.waiting_until is not None:
            if self.state is None and port.now() < self.waiting_until:
                return
            self.waiting_until = None
        if self.cancelling:
            return
        if self.order_id is not None:
            try:
                if self._send_updates(port):
                    return
            except NoRoute:
                pass  # the route ended, or a new one replaced it: ask for update 0
        try:
            first = port.get_order(self, None)
        except NoRoute:
            return  # no route: nothing to drive (the vehicle finishes what it has)
        assert first is not None  # update 0 is never a 204
        if first["orderId"] != self.order_id and not self._start_order(port, first):
            return
        self._send_updates(port)

    def _start_order(self, port: Port, first: dict[str, Any]) -> bool:
        state = self.state or {}
        route = port.get_route(self)
        self.order_id = first["orderId"]
        self.sent = []
        self.broken = None
        self.refused_sequence = None
        reported = int(route["reported"]) if route else 0
        self.reported_sequence = 2 * reported
        self.last_report = float(route["steps"][reported]["atime"]) if route else \
            float("-inf")
        if state.get("orderId") == self.order_id:
            # A bridge restarted: the vehicle has updates up to its orderUpdateId; rebuild
            # them from the service (which answers each the same again), send nothing.
            have = int(state.get("orderUpdateId", 0))
            self.sent.append(self._message(port, first))
            for n in range(have):
                update = port.get_order(self, n)
                if update is None:
                    break
                self.sent.append(self._message(port, update))
            log.info("vehicle %s/%s has order %s up to update %d: picked up",
                     self.manufacturer, self.serial, self.order_id, self.update_id)
            return True
        if msg.has_order(state):
            self._cancel(port, f"it still holds order {state.get('orderId')!r}")
            return False
        self._publish_order(port, first)
        return True

    def _send_updates(self, port: Port) -> bool:
        """Publish updates after the last one sent; True when the route is still ours."""
        while True:
            update = port.get_order(self, self.update_id)
            if update is None:
                return True
            if update["orderId"] != self.order_id:
                return False
            self._publish_order(port, update)

    def _theta(self) -> float | None:
        """The heading the vehicle last reported (`agvPosition.theta`), if any."""
        position = (self.state or {}).get("agvPosition")
        theta = position.get("theta") if isinstance(position, dict) else None
        return float(theta) if isinstance(theta, int | float) else None

    def _message(self, port: Port, order: dict[str, Any]) -> dict[str, Any]:
        header = port.header_id(self, "order")
        self.order_headers.add(header)
        # The service's first theta is the heading reported at the last node; the state
        # in hand is fresher (a vehicle turned by an operator, a bridge restarted).
        return msg.order_message(order, header, port.now(), self._theta())

    def _publish_order(self, port: Port, order: dict[str, Any]) -> None:
        message = self._message(port, order)
        self.sent.append(message)
        self.resent_at = port.now()  # its states until it takes this one show the last
        port.publish(self, "order", message)
        released = [n["nodeId"] for n in message["nodes"] if n["released"]]
        log.info("order %s update %d to %s/%s: base to node %s, %d horizon nodes",
                 self.order_id, order["orderUpdateId"], self.manufacturer, self.serial,
                 released[-1] if released else "-",
                 sum(1 for n in message["nodes"] if not n["released"]))

    def _cancel(self, port: Port, why: str) -> None:
        log.info("cancelOrder to %s/%s: %s", self.manufacturer, self.serial, why)
        self.cancelling = True
        self.instant(port, [msg.action("cancelOrder")])

    def stop_now(self, port: Port) -> None:
        """`DELETE …/routes/{agv_id}?stop=now`: cancelOrder; the service sends no more
        updates of the order and keeps what was released held (the vehicle stops where
        it is, maybe mid-edge)."""
        log.warning("cancelOrder to %s/%s: its route was cancelled with stop=now",
                    self.manufacturer, self.serial)
        self.instant(port, [msg.action("cancelOrder")])

    def instant(self, port: Port, actions: list[dict[str, Any]]) -> None:
        port.publish(self, "instantActions", msg.instant_actions(
            self.manufacturer, self.serial, port.header_id(self, "instantActions"),
            port.now(), actions))

    def request_state(self, port: Port) -> None:
        self.instant(port, [msg.action("stateRequest")])

    # -- states: vehicle -> service -----------------------------------------------------
    def on_state(self, port: Port, state: dict[str, Any], received: float) -> None:
        self.state = state
        if self.connection is not None and self.connection != "ONLINE":
            # It publishes, so it is connected: vda-5050-lib 1.4 does not publish ONLINE
            # again when it reconnects to a broker that restarted (whose shutdown sent
            # its last will, CONNECTIONBROKEN).
            self.connection = "ONLINE"
            port.patch(self, {"connection": "ONLINE"})
        self._rejections(port, state)
        if self.cancelling and not msg.has_order(state):
            self.cancelling = False
            self.sync(port)
            return
        if self.waiting_until is not None:
            self.sync(port)
        if self.order_id is None or state.get("orderId") != self.order_id:
            if self.order_id is not None and self.sent:
                log.debug("state of order %r from %s/%s, ours is %r: ignored",
                          state.get("orderId"), self.manufacturer, self.serial, self.order_id)
                self._resend(port, state, -1)
            return
        self._progress(port, state, received)
        self._breakdown(port, state, received)
        self._resend(port, state, int(state.get("orderUpdateId", 0)))

    def _progress(self, port: Port, state: dict[str, Any], received: float) -> None:
        found = msg.progress(state, self.order_id, self.reported_sequence)
        if found is None or found.sequence_id == self.refused_sequence:
            return
        if not self._sent_node(found.sequence_id, found.node):
            log.warning("%s/%s shows node %s at sequence id %d, which order %s does not "
                        "have there: ignored", self.manufacturer, self.serial, found.node,
                        found.sequence_id, self.order_id)
            self.refused_sequence = found.sequence_id
            return
        at = msg.report_time(state, received, self.last_report)
        if port.report_progress(self, found.node, at, found.step, self._theta()):
            self.reported_sequence = found.sequence_id
            self.last_report = at
        else:  # refused (e.g. reported before a restart): not again for the same state
            self.refused_sequence = found.sequence_id

    def _sent_node(self, sequence: int, node: str) -> bool:
        """Whether a released node of what we sent has that sequence id and node id."""
        return any(n["sequenceId"] == sequence and n["nodeId"] == node and n["released"]
                   for message in self.sent for n in message["nodes"])

    def _breakdown(self, port: Port, state: dict[str, Any], received: float) -> None:
        why = msg.breakdown(state)
        if why == self.broken:
            return
        if why is not None:
            log.warning("%s/%s cannot drive on (%s): a breakdown at node %s",
                        self.manufacturer, self.serial, why, state.get("lastNodeId"))
            port.report_delay(self, None)
        else:
            log.info("%s/%s drives again at %s", self.manufacturer, self.serial,
                     msg.readable_time(received))
            port.report_delay(self, max(received, self.last_report))
        self.broken = why

    def _resend(self, port: Port, state: dict[str, Any], has: int) -> None:
        """Send again, in order, the updates the vehicle shows it lacks."""
        if has >= self.update_id or port.now() - self.resent_at < RESEND_EVERY:
            return
        if has < 0 and msg.has_order(state):
            self._cancel(port, f"it holds order {state.get('orderId')!r}, not ours")
            return
        self.resent_at = port.now()
        log.info("%s/%s shows update %d of order %s, %d sent: sending the rest again",
                 self.manufacturer, self.serial, has, self.order_id, self.update_id)
        for message in self.sent[has + 1:]:
            port.publish(self, "order", message)

    def _rejections(self, port: Port, state: dict[str, Any]) -> None:
        for found in msg.rejections(state, self.order_headers):
            if (found.header_id, found.error_type) in self.seen_rejections:
                continue
            self.seen_rejections.add((found.header_id, found.error_type))
            log.warning("%s/%s rejected the order of header %d: %s", self.manufacturer,
                        self.serial, found.header_id, found.text)
            port.patch(self, {"last_error": found.text})

    def on_connection(self, port: Port, state: str) -> None:
        if state == self.connection:
            return
        came_back = state == "ONLINE"
        self.connection = state
        port.patch(self, {"connection": state})
        if came_back:
            self.request_state(port)
