"""VDA 5050 2.0 messages as the bridge writes and reads them: pure functions, no broker,
no API (tested without either, tests/vda5050/test_messages.py).

Written against what a third-party vehicle does (shared/docs/vda5050-virtual-agv.md), not
only the standard's text: the header `version` is exactly "2.0.0"; instant actions carry
their list under both `actions` (the 2.0 schema) and `instantActions` (what vda-5050-lib
reads); a node whose heading is unknown has no `theta` at all (null is not a number to the
schema); a new order's first node carries the heading the vehicle reported, since the
vehicle rejects an order whose first `theta` is more than 20° off its own.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

__all__ = [
    "VERSION",
    "Progress",
    "Rejection",
    "action",
    "breakdown",
    "has_order",
    "instant_actions",
    "order_message",
    "parse_timestamp",
    "parse_topic",
    "progress",
    "readable_time",
    "rejections",
    "report_time",
    "timestamp",
    "topic",
]

VERSION = "2.0.0"
#: Topics the bridge reads and writes, after `{interface}/v2/{manufacturer}/{serial}/`.
KINDS = ("order", "instantActions", "state", "connection", "visualization", "factsheet")


def topic(interface: str, manufacturer: str, serial: str, kind: str) -> str:
    return f"{interface}/v2/{manufacturer}/{serial}/{kind}"


def parse_topic(name: str, interface: str) -> tuple[str, str, str] | None:
    """(manufacturer, serial number, kind) of one of our interface's topics, else None."""
    parts = name.split("/")
    if len(parts) != 5 or parts[0] != interface or parts[1] != "v2" or parts[4] not in KINDS:
        return None
    return parts[2], parts[3], parts[4]


def timestamp(at: float) -> str:
    """ISO 8601 in UTC with milliseconds, as the 2.0 schema's date-time wants it."""
    return datetime.fromtimestamp(at, UTC).isoformat(timespec="milliseconds").replace(
        "+00:00", "Z")


def parse_timestamp(text: object) -> float | None:
    """Unix seconds of a header timestamp; None when it is missing or not a date-time."""
    if not isinstance(text, str):
        return None
    try:
        parsed = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        return None
    if parsed.tzinfo is None:  # a vehicle that leaves the zone out means UTC (the standard)
        parsed = parsed.replace(tzinfo=UTC)
    return parsed.timestamp()


def readable_time(at: float) -> str:
    """A time for a log line a person reads: the clock time in UTC for Unix times, else
    seconds (maps whose clock starts at 0)."""
    if at > 1e8:
        return datetime.fromtimestamp(at, UTC).strftime("%H:%M:%S.%f")[:-3] + " UTC"
    return f"{at:.3f} s"


def _header(header_id: int, manufacturer: str, serial: str, at: float) -> dict[str, Any]:
    return {"headerId": header_id, "timestamp": timestamp(at), "version": VERSION,
            "manufacturer": manufacturer, "serialNumber": serial}


def order_message(order: dict[str, Any], header_id: int, at: float,
                  vehicle_theta: float | None) -> dict[str, Any]:
    """The order (or order update) the order endpoint answered, as it goes on the wire.

    Its own header (our id for that topic, the time of sending); no null `theta`; on update
    0 the first node's `theta` is the vehicle's as reported (`vehicle_theta`), or absent
    when unknown — the route's own heading there may be the one it will leave with, which
    a vehicle standing otherwise would refuse."""
    message = dict(order)
    message.update(_header(header_id, order["manufacturer"], order["serialNumber"], at))
    nodes = []
    for i, node in enumerate(order["nodes"]):
        node = dict(node)
        position = dict(node.get("nodePosition") or {})
        if i == 0 and order["orderUpdateId"] == 0:
            position.pop("theta", None)
            if vehicle_theta is not None and math.isfinite(vehicle_theta):
                position["theta"] = vehicle_theta
        elif position.get("theta") is None:
            position.pop("theta", None)
        if position:
            node["nodePosition"] = position
        nodes.append(node)
    message["nodes"] = nodes
    message["edges"] = [dict(edge) for edge in order["edges"]]
    return message


def action(action_type: str, parameters: dict[str, Any] | None = None) -> dict[str, Any]:
    """One instant action, with an id of its own."""
    return {"actionId": f"{action_type}-{uuid.uuid4().hex[:12]}", "actionType": action_type,
            "blockingType": "HARD" if action_type == "cancelOrder" else "NONE",
            "actionParameters": [{"key": k, "value": v} for k, v in (parameters or {}).items()]}


def instant_actions(manufacturer: str, serial: str, header_id: int, at: float,
                    actions: list[dict[str, Any]]) -> dict[str, Any]:
    """An instantActions message, the list under both names (2.0's `actions`, and the 1.1
    name `instantActions` that vda-5050-lib 1.4 reads)."""
    return _header(header_id, manufacturer, serial, at) | {
        "actions": actions, "instantActions": actions}


def has_order(state: dict[str, Any]) -> bool:
    """The vehicle still holds nodes or edges of its order (driving, waiting at the end of
    its base, or holding a horizon it will never drive)."""
    return bool(state.get("nodeStates")) or bool(state.get("edgeStates"))


@dataclass(frozen=True, slots=True)
class Progress:
    node: str
    step: int
    sequence_id: int


def progress(state: dict[str, Any], order_id: str | None, reported_sequence: int
             ) -> Progress | None:
    """The progress report a state makes: only for our current order, only when
    `lastNodeSequenceId` moved beyond what was reported (a duplicate or an older state
    repeats nothing), only for a node (even sequence id)."""
    if order_id is None or state.get("orderId") != order_id:
        return None
    sequence = state.get("lastNodeSequenceId")
    node = state.get("lastNodeId")
    if not isinstance(sequence, int) or isinstance(sequence, bool) or not node:
        return None
    if sequence <= reported_sequence or sequence % 2:
        return None
    # A vehicle that has just taken a new order may still show the last node of the one
    # before (vda-5050-lib does, in the state that accepts it): the nodes it has yet to
    # reach all come after the last one it reached, else that node is not of this order.
    ahead = [n.get("sequenceId") for n in state.get("nodeStates") or [] if isinstance(n, dict)]
    if any(isinstance(k, int) and k <= sequence for k in ahead):
        return None
    return Progress(str(node), sequence // 2, sequence)


def report_time(state: dict[str, Any], received: float, last_report: float) -> float:
    """A report's time: the earlier of the state's own timestamp and when the bridge got it
    (a vehicle's clock may run ahead; a message may sit in a queue), never before the AGV's
    last report (a vehicle's clock may run behind)."""
    stamped = parse_timestamp(state.get("timestamp"))
    at = received if stamped is None else min(stamped, received)
    return max(at, last_report)


def breakdown(state: dict[str, Any]) -> str | None:
    """Why the vehicle cannot drive on: paused, or a FATAL error; None when it can."""
    if state.get("paused") is True:
        return "paused"
    for error in state.get("errors") or []:
        if isinstance(error, dict) and error.get("errorLevel") == "FATAL":
            return f"FATAL {error.get('errorType', 'error')}"
    return None


@dataclass(frozen=True, slots=True)
class Rejection:
    header_id: int
    error_type: str
    description: str

    @property
    def text(self) -> str:
        return f"{self.error_type}: {self.description}" if self.description \
            else self.error_type


def rejections(state: dict[str, Any], sent_headers: set[int]) -> list[Rejection]:
    """The state's errors that reference the header id of an order we sent (they pile up
    on the vehicle until an order is accepted: the caller keeps those it has seen)."""
    found = []
    for error in state.get("errors") or []:
        if not isinstance(error, dict):
            continue
        for ref in error.get("errorReferences") or []:
            if not isinstance(ref, dict) or ref.get("referenceKey") != "headerId":
                continue
            try:
                header = int(str(ref.get("referenceValue")))  # a string in the standard
            except (TypeError, ValueError):
                continue
            if header in sent_headers:
                found.append(Rejection(header, str(error.get("errorType", "error")),
                                       str(error.get("errorDescription", ""))))
    return found
