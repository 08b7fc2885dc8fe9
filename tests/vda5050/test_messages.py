"""The bridge's message mapping without a broker or a service: app/vda5050/messages.py's
functions, and app/vda5050/vehicle.py's decisions against a recording Port (the order
endpoint's answers given as data, as the service answers them)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import pytest

from app.vda5050 import messages as msg
from app.vda5050.vehicle import NoRoute, Vehicle

T0 = 1_798_000_000.0  # a Unix time, as on a bridge-driven map


def order(update: int, first: int, released: int, last: int, order_id: str = "A-1"
          ) -> dict[str, Any]:
    """An order endpoint answer: nodes of steps first..last (node id = 10 + step)."""
    nodes = [{"nodeId": str(10 + k), "sequenceId": 2 * k, "released": k <= released,
              "nodePosition": {"x": float(k), "y": 0.0, "theta": None if k == last else 0.0,
                               "mapId": "m"}, "actions": []}
             for k in range(first, last + 1)]
    edges = [{"edgeId": f"{10 + k}-{11 + k}", "sequenceId": 2 * k + 1,
              "released": k + 1 <= released, "startNodeId": str(10 + k),
              "endNodeId": str(11 + k), "maxSpeed": 2.0, "length": 1.0, "actions": []}
             for k in range(first, last)]
    return {"headerId": update, "timestamp": "2026-12-24T00:00:00.000Z", "version": "2.0.0",
            "manufacturer": "acme", "serialNumber": "A", "orderId": order_id,
            "orderUpdateId": update, "nodes": nodes, "edges": edges}


def state(order_id: str, update: int, sequence: int, remaining: list[int],
          at: float = T0, **extra: Any) -> dict[str, Any]:
    return {"headerId": 1, "timestamp": msg.timestamp(at), "version": "2.0.0",
            "manufacturer": "acme", "serialNumber": "A", "orderId": order_id,
            "orderUpdateId": update, "lastNodeId": str(10 + sequence // 2),
            "lastNodeSequenceId": sequence, "driving": bool(remaining),
            "nodeStates": [{"nodeId": str(10 + k // 2), "sequenceId": k, "released": True}
                           for k in remaining],
            "edgeStates": [], "errors": [], "paused": False,
            "agvPosition": {"x": 0.0, "y": 0.0, "theta": 1.5, "mapId": "m",
                            "positionInitialized": True}} | extra


@dataclass
class FakePort:
    """The service's order updates as a list (index = update id), and every call made."""

    updates: list[dict[str, Any]]
    order_id: str = "A-1"
    clock: float = T0
    calls: list[tuple[Any, ...]] = field(default_factory=list)
    headers: int = 0

    def now(self) -> float:
        return self.clock

    def header_id(self, vehicle: Vehicle, kind: str) -> int:
        self.headers += 1
        return self.headers

    def publish(self, vehicle: Vehicle, kind: str, message: dict[str, Any]) -> bool:
        self.calls.append(("publish", kind, message))
        return True

    def get_order(self, vehicle: Vehicle, after: int | None) -> dict[str, Any] | None:
        if not self.updates:
            raise NoRoute("no route")
        if after is None:
            return self.updates[0]
        if after >= len(self.updates):
            raise NoRoute("never sent")
        return self.updates[after + 1] if after + 1 < len(self.updates) else None

    def get_route(self, vehicle: Vehicle) -> dict[str, Any] | None:
        return {"reported": 0, "steps": [{"atime": T0}]}

    def report_progress(self, vehicle: Vehicle, node: str, time: float, step: int,
                        heading: float | None = None) -> bool:
        self.calls.append(("progress", node, step, time))
        return True

    def report_delay(self, vehicle: Vehicle, until: float | None) -> None:
        self.calls.append(("delay", until))

    def patch(self, vehicle: Vehicle, fields: dict[str, Any]) -> None:
        self.calls.append(("patch", fields))

    def of(self, kind: str) -> list[tuple[Any, ...]]:
        return [c for c in self.calls if c[0] == kind]

    def orders(self) -> list[dict[str, Any]]:
        return [c[2] for c in self.calls if c[0] == "publish" and c[1] == "order"]


def vehicle() -> Vehicle:
    return Vehicle("m", "A", "acme", "A")


def started(port: FakePort, theta: float = 1.5) -> Vehicle:
    v = vehicle()
    v.state = state("", 0, 0, [], agvPosition={"x": 0.0, "y": 0.0, "theta": theta,
                                               "mapId": "m"})
    v.sync(port)
    return v


# -- messages -------------------------------------------------------------------------------
def test_topics() -> None:
    assert msg.topic("uagv", "acme", "A1", "order") == "uagv/v2/acme/A1/order"
    assert msg.parse_topic("uagv/v2/acme/A1/state", "uagv") == ("acme", "A1", "state")
    assert msg.parse_topic("other/v2/acme/A1/state", "uagv") is None
    assert msg.parse_topic("uagv/v1/acme/A1/state", "uagv") is None


def test_timestamps_round_trip_and_read_as_clock_times() -> None:
    text = msg.timestamp(T0 + 0.25)
    assert text.endswith("Z") and msg.parse_timestamp(text) == pytest.approx(T0 + 0.25)
    assert msg.parse_timestamp("not a time") is None
    assert msg.readable_time(T0) == "04:26:40.000 UTC"  # not "1.798e+09 s"
    assert msg.readable_time(12.5) == "12.500 s"


def test_order_message_header_and_theta() -> None:
    sent = msg.order_message(order(0, 0, 2, 4), 77, T0, vehicle_theta=-3.1)
    assert sent["headerId"] == 77 and sent["version"] == "2.0.0"
    assert msg.parse_timestamp(sent["timestamp"]) == pytest.approx(T0)
    # The first node carries the vehicle's own heading, an unknown heading no theta at all.
    assert sent["nodes"][0]["nodePosition"]["theta"] == -3.1
    assert "theta" not in sent["nodes"][-1]["nodePosition"]
    assert sent["nodes"][1]["nodePosition"]["theta"] == 0.0
    unknown = msg.order_message(order(0, 0, 2, 4), 78, T0, vehicle_theta=None)
    assert "theta" not in unknown["nodes"][0]["nodePosition"]
    # An update's stitching node keeps the route's heading.
    update = msg.order_message(order(1, 2, 3, 4), 79, T0, vehicle_theta=-3.1)
    assert update["nodes"][0]["nodePosition"]["theta"] == 0.0


def test_instant_actions_under_both_names() -> None:
    body = msg.instant_actions("acme", "A", 5, T0, [msg.action("stateRequest")])
    assert body["actions"] == body["instantActions"]
    assert body["actions"][0]["actionType"] == "stateRequest"
    assert body["version"] == "2.0.0"


def test_progress_only_for_our_order_and_a_new_node() -> None:
    assert msg.progress(state("A-1", 0, 2, [4, 6]), "A-1", 0) == msg.Progress("11", 1, 2)
    assert msg.progress(state("A-1", 0, 2, [4, 6]), "A-1", 2) is None  # a duplicate
    assert msg.progress(state("A-1", 0, 2, [4, 6]), "A-1", 4) is None  # an older state
    assert msg.progress(state("B-7", 0, 2, [4, 6]), "A-1", 0) is None  # not our order
    # A new order taken while the state still shows the last order's node (seq 18).
    assert msg.progress(state("A-1", 0, 18, [0, 2, 4]), "A-1", 0) is None


def test_report_time_is_the_earlier_and_never_before_the_last() -> None:
    s = state("A-1", 0, 2, [], at=T0 + 5)
    assert msg.report_time(s, T0 + 4, T0) == T0 + 4  # vehicle clock ahead: receive time
    assert msg.report_time(s, T0 + 6, T0) == pytest.approx(T0 + 5)  # queued: its stamp
    assert msg.report_time(s, T0 + 6, T0 + 5.5) == T0 + 5.5  # never before the last
    assert msg.report_time(s | {"timestamp": "bad"}, T0 + 6, T0) == T0 + 6


def test_breakdown_and_rejections() -> None:
    assert msg.breakdown(state("A-1", 0, 2, [])) is None
    assert msg.breakdown(state("A-1", 0, 2, [], paused=True)) == "paused"
    fatal = {"errorType": "batteryLowError", "errorLevel": "FATAL", "errorReferences": []}
    assert msg.breakdown(state("A-1", 0, 2, [], errors=[fatal])) == "FATAL batteryLowError"
    error = {"errorType": "validationError", "errorLevel": "WARNING",
             "errorDescription": "first node too far",
             "errorReferences": [{"referenceKey": "headerId", "referenceValue": "7"}]}
    found = msg.rejections(state("A-1", 0, 2, [], errors=[error]), {7})
    assert [r.text for r in found] == ["validationError: first node too far"]
    assert msg.rejections(state("A-1", 0, 2, [], errors=[error]), {8}) == []


# -- a vehicle's decisions ---------------------------------------------------------------
def test_a_new_route_is_update_0_then_the_updates() -> None:
    port = FakePort([order(0, 0, 1, 4), order(1, 1, 3, 4)])
    v = started(port, theta=1.5)
    sent = port.orders()
    assert [o["orderUpdateId"] for o in sent] == [0, 1]
    assert sent[0]["nodes"][0]["nodePosition"]["theta"] == 1.5
    assert v.order_id == "A-1" and v.update_id == 1
    v.sync(port)  # nothing new: nothing sent
    assert len(port.orders()) == 2


def test_states_become_progress_in_order_never_early() -> None:
    port = FakePort([order(0, 0, 2, 4)])
    v = started(port)
    v.on_state(port, state("A-1", 0, 2, [4], at=T0 + 1), T0 + 1.1)
    v.on_state(port, state("A-1", 0, 2, [4], at=T0 + 1), T0 + 1.2)  # duplicate
    v.on_state(port, state("A-1", 0, 0, [2, 4], at=T0 + 0.5), T0 + 1.3)  # out of order
    v.on_state(port, state("B-9", 0, 4, [], at=T0 + 2), T0 + 2)  # another order
    v.on_state(port, state("A-1", 0, 4, [], at=T0 + 2), T0 + 2.1)
    assert port.of("progress") == [("progress", "11", 1, T0 + 1),
                                   ("progress", "12", 2, pytest.approx(T0 + 2))]


def test_a_node_we_never_released_is_not_reported() -> None:
    port = FakePort([order(0, 0, 1, 4)])
    v = started(port)
    v.on_state(port, state("A-1", 0, 4, [], at=T0 + 1), T0 + 1)  # step 2: not released
    assert port.of("progress") == []


def test_pause_is_a_breakdown_and_its_end() -> None:
    port = FakePort([order(0, 0, 2, 4)])
    v = started(port)
    v.on_state(port, state("A-1", 0, 2, [4], paused=True), T0 + 1)
    v.on_state(port, state("A-1", 0, 2, [4], paused=True), T0 + 2)
    v.on_state(port, state("A-1", 0, 2, [4]), T0 + 3)
    assert port.of("delay") == [("delay", None), ("delay", T0 + 3)]


def test_missing_updates_are_sent_again_in_order() -> None:
    port = FakePort([order(0, 0, 1, 4), order(1, 1, 2, 4), order(2, 2, 4, 4)])
    v = started(port)
    assert v.update_id == 2
    port.calls.clear()
    port.clock += 5  # past the re-send interval
    v.on_state(port, state("A-1", 0, 2, [4]), port.clock)  # it has update 0 only
    assert [o["orderUpdateId"] for o in port.orders()] == [1, 2]


def test_leftovers_of_another_order_are_cancelled_first() -> None:
    port = FakePort([order(0, 0, 2, 4, order_id="A-2")])
    v = vehicle()
    v.state = state("A-1", 3, 8, [10, 12])  # still holds a horizon of its last order
    v.sync(port)
    actions = [c[2]["actions"][0]["actionType"] for c in port.calls if c[0] == "publish"]
    assert actions == ["cancelOrder"] and port.orders() == []
    v.on_state(port, state("A-1", 3, 8, []), T0 + 1)  # cancelled: lists empty
    assert [o["orderId"] for o in port.orders()] == ["A-2"]


def test_a_restarted_bridge_picks_up_without_sending_again() -> None:
    port = FakePort([order(0, 0, 1, 4), order(1, 1, 3, 4), order(2, 3, 4, 4)])
    v = vehicle()
    v.state = state("A-1", 1, 2, [4, 6])  # the vehicle has update 1
    v.sync(port)
    # Updates 0 and 1 rebuilt from the service, only update 2 published.
    assert [o["orderUpdateId"] for o in port.orders()] == [2]
    assert v.update_id == 2


def test_rejections_are_written_once() -> None:
    port = FakePort([order(0, 0, 1, 4)])
    v = started(port)
    header = port.orders()[0]["headerId"]
    error = {"errorType": "validationError", "errorLevel": "WARNING",
             "errorReferences": [{"referenceKey": "headerId",
                                  "referenceValue": str(header)}]}
    v.on_state(port, state("", 0, 0, [], errors=[error]), T0 + 1)
    v.on_state(port, state("", 0, 0, [], errors=[error]), T0 + 2)  # they pile up
    assert port.of("patch") == [("patch", {"last_error": "validationError"})]


def test_connection_changes_are_written_and_online_asks_for_state() -> None:
    port = FakePort([])
    v = vehicle()
    v.on_connection(port, "ONLINE")
    v.on_connection(port, "ONLINE")
    v.on_connection(port, "CONNECTIONBROKEN")
    assert port.of("patch") == [("patch", {"connection": "ONLINE"}),
                                ("patch", {"connection": "CONNECTIONBROKEN"})]
    assert [c[2]["actions"][0]["actionType"] for c in port.of("publish")] == ["stateRequest"]
    v.on_state(port, state("", 0, 0, []), T0)  # it publishes again: it is back
    assert port.of("patch")[-1] == ("patch", {"connection": "ONLINE"})
    assert math.isfinite(T0)


def test_service_messages_write_unix_times_as_clock_times() -> None:
    from app.core.errors import format_span, format_time

    assert format_time(T0) == "2026-12-23 04:26:40.000 UTC"
    assert format_time(12.5) == "12.5 s"
    assert format_span(T0, math.inf) == "[2026-12-23 04:26:40.000 UTC, no end]"
    assert format_span(1.0, 2.0) == "[1, 2] s"
