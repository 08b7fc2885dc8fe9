"""A map's snapshot as versioned data: `encode` a `journal.FleetState` to bytes, `decode`
bytes (of any format a release wrote) back to one.

Why not pickle, as before: a pickle names the core's classes and fields, so renaming one
made every saved state file unreadable, and an upgrade meant draining the service. A
snapshot is now a JSON document of plain dicts, lists, strings, numbers, booleans and
nulls with field names of its own, and a format number:

    {"format": 4, "spec": {...}, "windows": [{"node": {...}} | {"lane": {...}}, ...],
     "routes": {agv: {...}}, "idle": {...}, "events": [...], "closures": {...}, ...}

This module owns those names: a core class may change its own freely, as long as
`_encode_*` and `_decode_*` below still write and read the document. A change of the
document itself bumps `SNAPSHOT_FORMAT` and adds an upgrade from the format before
(`_UPGRADES`), so every file a release wrote still loads: `decode` brings an old document
up one format at a time, and the store writes the current format only (it takes a new
snapshot of a map every AGV_STATE_COMPACT_OPS changes).

Open ends are infinite floats (a window with no end, an idle AGV there since always, a
breakdown's delay): RFC 8259 has no spelling for them, so they are written as Python's
json module (and JSON5, and most lenient parsers) writes them, `Infinity` and
`-Infinity`; everything else is strict JSON.

Formats: 1 to 3 were pickles of `FleetState` as its classes stood (each release read
only its own); 3 is the one the release before format 4 wrote, and is upgraded here; 4
is the first JSON document. Formats 1 and 2 were already refused by the release that
wrote 3, and are refused here too.
"""

from __future__ import annotations

import io
import json
import pickle
from collections.abc import Callable
from typing import Any, ClassVar

from app.core.closures import Closure, LanePart
from app.core.dispatch import Wait
from app.core.events import Event
from app.core.fleet import IdleAgv
from app.core.journal import SNAPSHOT_FORMAT, FleetState
from app.core.kinematics import VehicleProfile
from app.core.route import PlanStats, Route, Step
from app.core.vda_link import VdaLink
from app.core.windows import LaneWindow, NodeWindow

__all__ = ["SNAPSHOT_FORMAT", "SnapshotUnreadable", "decode", "encode"]

Doc = dict[str, Any]


class SnapshotUnreadable(ValueError):
    """The bytes are not a snapshot this code can read (damaged, or of an unknown
    format); the store names its file or database and the map."""


# -- writing -------------------------------------------------------------------------------
def encode(state: FleetState) -> bytes:
    """The state as a document of the current format (UTF-8 JSON)."""
    return json.dumps(_encode(state), separators=(",", ":"), ensure_ascii=False).encode()


def _encode(s: FleetState) -> Doc:
    return {
        "format": SNAPSHOT_FORMAT,
        "spec": s.spec,  # already plain data: what `map.add` records (journal.map_spec)
        "windows": [_encode_window(w) for w in s.windows],  # in the table's order of ids
        "next_window_id": s.next_window_id,
        "routes": {agv: _encode_route(r) for agv, r in s.routes.items()},
        "idle": {agv: _encode_idle(i) for agv, i in s.idle.items()},
        "map_time": s.map_time,
        "events": [{"id": e.id, "type": e.type, "data": _encode_event_data(e.data)}
                   for e in s.events],
        "next_event_id": s.next_event_id,
        "hold_pending": dict(s.hold_pending),
        "closures": {i: _encode_closure(c) for i, c in s.closures.items()},
        "closure_pending": dict(s.closure_pending),
        "next_closure": s.next_closure,
        "vehicles": {agv: _encode_vehicle(v) for agv, v in s.vehicles.items()},
        "movable": sorted(s.movable),
        "links": {agv: {"manufacturer": link.manufacturer,
                        "serial_number": link.serial_number,
                        "connection": link.connection, "last_error": link.last_error}
                  for agv, link in s.links.items()},
        "order_rejections": s.order_rejections,
        "reported_heading": dict(s.reported_heading),
    }


def _encode_window(w: NodeWindow | LaneWindow) -> Doc:
    if isinstance(w, NodeWindow):
        return {"node": {"id": w.id, "kind": w.kind, "holder": w.holder, "node": w.node,
                         "start": w.start, "end": w.end, "atime": w.atime, "dtime": w.dtime,
                         "tnode": w.tnode, "step": w.step, "released": w.released,
                         "blocked": w.blocked, "order": w.order}}
    return {"lane": {"id": w.id, "holder": w.holder, "lane": w.lane,
                     "direction": w.direction, "arc": w.arc, "start": w.start, "end": w.end,
                     "step": w.step, "order": w.order}}


def _encode_step(s: Step) -> list[Any]:
    # A list, as the journal's route records have it (a route has many steps).
    return [s.node, s.atime, s.dtime, s.tnode, s.heading_in, s.heading_out, s.arc_in]


def _encode_wait(w: Wait) -> Doc:
    return {"node": w.node, "lane": None if w.lane is None else list(w.lane),
            "agv_id": w.agv_id, "hold_id": w.hold_id, "closure_id": w.closure_id}


def _encode_vehicle(v: VehicleProfile) -> Doc:
    return {"speed": v.speed, "acceleration": v.acceleration,
            "deceleration": v.deceleration, "rotation_time": v.rotation_time,
            "clearance": v.clearance}


def _encode_route(r: Route) -> Doc:
    st = r.stats
    return {
        "agv_id": r.agv_id, "steps": [_encode_step(s) for s in r.steps],
        "start_time": r.start_time,
        "stats": {"algorithm": st.algorithm, "heuristic": st.heuristic,
                  "heuristic_used": st.heuristic_used, "expanded": st.expanded,
                  "generated": st.generated, "reopened": st.reopened,
                  "planning_ms": st.planning_ms, "heuristic_warm": st.heuristic_warm},
        "window_ids": list(r.window_ids), "start_heading": r.start_heading,
        "held_from": r.held_from, "reported": r.reported,
        "released_until": r.released_until,
        "waiting_for": [_encode_wait(w) for w in r.waiting_for],
        "blocked": r.blocked, "blocked_from": r.blocked_from,
        "blocked_by": [_encode_wait(w) for w in r.blocked_by],
        "delay": None if r.delay is None else list(r.delay),
        "cancelled": r.cancelled, "stop_now": r.stop_now,
        "order_updates": list(r.order_updates), "order_shapes": list(r.order_shapes),
        "order_id": r.order_id,
        "vehicle": None if r.vehicle is None else _encode_vehicle(r.vehicle),
        "reason": r.reason, "for_agv": r.for_agv, "released_at": r.released_at,
    }


def _encode_idle(i: IdleAgv) -> Doc:
    return {"agv_id": i.agv_id, "node": i.node, "heading": i.heading, "since": i.since,
            "window_id": i.window_id}


def _encode_closure(c: Closure) -> Doc:
    return {
        "id": c.id,
        "nodes": [[node, window] for node, window in c.nodes.items()],  # int keys, ordered
        "lanes": [{"lane": p.lane, "ends": list(p.ends), "window_id": p.window_id,
                   "before": sorted([agv, order, k] for agv, order, k in p.before)}
                  for p in c.lanes],
        "start": c.start, "end": c.end, "reason": c.reason,
        "affected": list(c.affected), "replanned": list(c.replanned),
        "waiting_for": [_encode_wait(w) for w in c.waiting_for],
    }


def _encode_event_data(data: object) -> Doc:
    """An event carries a copy of what changed (events.Event.data), tagged by its kind;
    the other events carry a plain dict of primitives (progress, delay, ...)."""
    if isinstance(data, Route):
        return {"route": _encode_route(data)}
    if isinstance(data, (NodeWindow, LaneWindow)):
        return {"window": _encode_window(data)}
    if isinstance(data, IdleAgv):
        return {"idle": _encode_idle(data)}
    if isinstance(data, Closure):
        return {"closure": _encode_closure(data)}
    if isinstance(data, dict):
        return {"data": data}
    raise TypeError(f"an event's data of type {type(data).__name__} has no snapshot form")


# -- reading -------------------------------------------------------------------------------
def decode(blob: bytes, fmt: int) -> FleetState:
    """The state a snapshot of format `fmt` (the store's column) holds, brought up to the
    current format first. Raises SnapshotUnreadable."""
    if fmt < _PICKLED:
        raise SnapshotUnreadable(
            f"snapshot format {fmt} is a pickle of an early release, which no release "
            f"since has read (this version reads formats {_PICKLED} to {SNAPSHOT_FORMAT})")
    if fmt > SNAPSHOT_FORMAT:
        raise SnapshotUnreadable(
            f"snapshot format {fmt} is unknown to this version, which reads formats "
            f"{_PICKLED} to {SNAPSHOT_FORMAT} (a newer version wrote it?)")
    try:
        if fmt == _PICKLED:
            doc = _from_pickle(blob)
        else:
            doc = _parse(blob)
            if doc.get("format") != fmt:
                raise SnapshotUnreadable(f"the document says format "
                                         f"{doc.get('format')!r}, its row says {fmt}")
        while doc["format"] < SNAPSHOT_FORMAT:
            doc = _UPGRADES[doc["format"]](doc)
        return _decode(doc)
    except SnapshotUnreadable:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise SnapshotUnreadable(f"snapshot format {fmt} with a missing or malformed "
                                 f"field ({type(exc).__name__}: {exc})") from exc


def _parse(blob: bytes) -> Doc:
    try:
        doc = json.loads(blob)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SnapshotUnreadable(f"not a JSON snapshot ({exc})") from exc
    if not isinstance(doc, dict):
        raise SnapshotUnreadable("not a JSON snapshot (no object at its top)")
    return doc


def _decode(d: Doc) -> FleetState:
    return FleetState(
        SNAPSHOT_FORMAT, dict(d["spec"]),
        [_decode_window(w) for w in d["windows"]], int(d["next_window_id"]),
        {agv: _decode_route(r) for agv, r in d["routes"].items()},
        {agv: _decode_idle(i) for agv, i in d["idle"].items()},
        float(d["map_time"]),
        [Event(int(e["id"]), str(e["type"]), _decode_event_data(e["data"]))
         for e in d["events"]], int(d["next_event_id"]),
        {k: bool(v) for k, v in d["hold_pending"].items()},
        {i: _decode_closure(c) for i, c in d["closures"].items()},
        {k: bool(v) for k, v in d["closure_pending"].items()},
        int(d["next_closure"]),
        {agv: _decode_vehicle(v) for agv, v in d["vehicles"].items()},
        set(d["movable"]),
        {agv: VdaLink(x["manufacturer"], x["serial_number"], x["connection"],
                      x["last_error"]) for agv, x in d["links"].items()},
        int(d["order_rejections"]),
        {agv: float(h) for agv, h in d["reported_heading"].items()},
    )


def _opt_float(x: Any) -> float | None:
    return None if x is None else float(x)


def _opt_int(x: Any) -> int | None:
    return None if x is None else int(x)


def _decode_window(d: Doc) -> NodeWindow | LaneWindow:
    (kind, w), = d.items()
    if kind == "node":
        return NodeWindow(w["id"], w["kind"], w["holder"], int(w["node"]), float(w["start"]),
                          float(w["end"]), _opt_float(w["atime"]), _opt_float(w["dtime"]),
                          w["tnode"], _opt_int(w["step"]), bool(w["released"]),
                          bool(w["blocked"]), _opt_float(w["order"]))
    if kind == "lane":
        return LaneWindow(w["id"], w["holder"], int(w["lane"]), int(w["direction"]),
                          int(w["arc"]), float(w["start"]), float(w["end"]), int(w["step"]),
                          _opt_float(w["order"]))
    raise ValueError(f"a window of kind {kind!r}")


def _decode_wait(d: Doc) -> Wait:
    lane = d["lane"]
    return Wait(_opt_int(d["node"]), None if lane is None else (int(lane[0]), int(lane[1])),
                d["agv_id"], d["hold_id"], d["closure_id"])


def _decode_vehicle(d: Doc) -> VehicleProfile:
    return VehicleProfile(float(d["speed"]), _opt_float(d["acceleration"]),
                          _opt_float(d["deceleration"]), float(d["rotation_time"]),
                          float(d["clearance"]))


def _decode_route(d: Doc) -> Route:
    st = d["stats"]
    delay = d["delay"]
    return Route(
        d["agv_id"],
        [Step(int(n), float(a), _opt_float(dt), bool(t), _opt_float(hi), _opt_float(ho),
              _opt_int(arc)) for n, a, dt, t, hi, ho, arc in d["steps"]],
        float(d["start_time"]),
        PlanStats(st["algorithm"], st["heuristic"], st["heuristic_used"],
                  int(st["expanded"]), int(st["generated"]), int(st["reopened"]),
                  float(st["planning_ms"]), bool(st["heuristic_warm"])),
        window_ids=list(d["window_ids"]), start_heading=_opt_float(d["start_heading"]),
        held_from=_opt_float(d["held_from"]), reported=int(d["reported"]),
        released_until=int(d["released_until"]),
        waiting_for=[_decode_wait(w) for w in d["waiting_for"]],
        blocked=_opt_int(d["blocked"]), blocked_from=_opt_int(d["blocked_from"]),
        blocked_by=tuple(_decode_wait(w) for w in d["blocked_by"]),
        delay=None if delay is None else (int(delay[0]), float(delay[1])),
        cancelled=bool(d["cancelled"]), stop_now=bool(d["stop_now"]),
        order_updates=[int(u) for u in d["order_updates"]],
        order_shapes=[int(s) for s in d["order_shapes"]], order_id=d["order_id"],
        vehicle=None if d["vehicle"] is None else _decode_vehicle(d["vehicle"]),
        reason=d["reason"], for_agv=d["for_agv"], released_at=_opt_float(d["released_at"]),
    )


def _decode_idle(d: Doc) -> IdleAgv:
    return IdleAgv(d["agv_id"], int(d["node"]), _opt_float(d["heading"]),
                   _opt_float(d["since"]), d["window_id"])


def _decode_closure(d: Doc) -> Closure:
    return Closure(
        d["id"], {int(node): window for node, window in d["nodes"]},
        [LanePart(int(p["lane"]), (int(p["ends"][0]), int(p["ends"][1])), p["window_id"],
                  {(agv, order, int(k)) for agv, order, k in p["before"]})
         for p in d["lanes"]],
        float(d["start"]), float(d["end"]), d["reason"], list(d["affected"]),
        list(d["replanned"]), [_decode_wait(w) for w in d["waiting_for"]])


def _decode_event_data(d: Doc) -> object:
    (kind, data), = d.items()
    decoders: dict[str, Callable[[Any], object]] = {
        "route": _decode_route, "window": _decode_window, "idle": _decode_idle,
        "closure": _decode_closure, "data": dict}
    if kind not in decoders:
        raise ValueError(f"an event's data of kind {kind!r}")
    return decoders[kind](data)


# -- format 3: the pickle ------------------------------------------------------------------
#: The classes a format-3 pickle names, by (module, name) as that release had them, with
#: their fields in declaration order (a frozen dataclass pickles its values as a list in
#: that order; the others as a dict) and the defaults of fields a class gained while
#: format 3 was written (a pickle made before lacks them). Frozen here, whatever the core's
#: classes are called or hold today: this is the record of what was written.
_V3_CLASSES: dict[tuple[str, str], tuple[str, tuple[str, ...], Doc]] = {
    ("app.core.journal", "FleetState"): ("FleetState", (
        "format", "spec", "windows", "next_window_id", "routes", "idle", "map_time",
        "events", "next_event_id", "hold_pending", "closures", "closure_pending",
        "next_closure", "vehicles", "movable", "links", "order_rejections",
        "reported_heading"), {"movable": set(), "links": {}, "order_rejections": 0,
                              "reported_heading": {}}),
    ("app.core.windows", "NodeWindow"): ("NodeWindow", (
        "id", "kind", "holder", "node", "start", "end", "atime", "dtime", "tnode", "step",
        "released", "blocked", "order"), {"atime": None, "dtime": None, "tnode": None,
                                          "step": None, "released": False,
                                          "blocked": False, "order": None}),
    ("app.core.windows", "LaneWindow"): ("LaneWindow", (
        "id", "holder", "lane", "direction", "arc", "start", "end", "step", "order"),
        {"order": None}),
    ("app.core.route", "Route"): ("Route", (
        "agv_id", "steps", "start_time", "stats", "window_ids", "start_heading",
        "held_from", "reported", "released_until", "waiting_for", "blocked",
        "blocked_from", "blocked_by", "delay", "cancelled", "stop_now", "order_updates",
        "order_shapes", "order_id", "vehicle", "reason", "for_agv", "released_at"), {
        "window_ids": [], "start_heading": None, "held_from": None, "reported": 0,
        "released_until": 0, "waiting_for": [], "blocked": None, "blocked_from": None,
        "blocked_by": (), "delay": None, "cancelled": False, "stop_now": False,
        "order_updates": [], "order_shapes": [], "order_id": "", "vehicle": None,
        "reason": "request", "for_agv": None, "released_at": None}),
    ("app.core.route", "Step"): ("Step", (
        "node", "atime", "dtime", "tnode", "heading_in", "heading_out", "arc_in"),
        {"arc_in": None}),
    ("app.core.route", "PlanStats"): ("PlanStats", (
        "algorithm", "heuristic", "heuristic_used", "expanded", "generated", "reopened",
        "planning_ms", "heuristic_warm"), {"expanded": 0, "generated": 0, "reopened": 0,
                                           "planning_ms": 0.0, "heuristic_warm": True}),
    ("app.core.fleet", "IdleAgv"): ("IdleAgv", (
        "agv_id", "node", "heading", "since", "window_id"), {}),
    ("app.core.closures", "Closure"): ("Closure", (
        "id", "nodes", "lanes", "start", "end", "reason", "affected", "replanned",
        "waiting_for"), {"affected": [], "replanned": [], "waiting_for": []}),
    ("app.core.closures", "LanePart"): ("LanePart", (
        "lane", "ends", "window_id", "before"), {"before": set()}),
    ("app.core.dispatch", "Wait"): ("Wait", (
        "node", "lane", "agv_id", "hold_id", "closure_id"), {"closure_id": None}),
    ("app.core.events", "Event"): ("Event", ("id", "type", "data"), {}),
    ("app.core.vda_link", "VdaLink"): ("VdaLink", (
        "manufacturer", "serial_number", "connection", "last_error"),
        {"connection": None, "last_error": None}),
    ("app.core.kinematics", "VehicleProfile"): ("VehicleProfile", (
        "speed", "acceleration", "deceleration", "rotation_time", "clearance"), {
        "speed": 1.0, "acceleration": 2.0, "deceleration": 2.0, "rotation_time": 1.0,
        "clearance": 0.5}),
}


# The window records lived in reservations.py in the first releases of format 3 (it still
# exports them, so their pickles name them there).
for _name in ("NodeWindow", "LaneWindow"):
    _V3_CLASSES[("app.core.reservations", _name)] = _V3_CLASSES[("app.core.windows", _name)]


class _Pickled:
    """A format-3 object as its fields (what the pickle held), not as a live class."""

    kind: ClassVar[str] = ""
    names: ClassVar[tuple[str, ...]] = ()
    defaults: ClassVar[Doc] = {}
    fields: Doc

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, list):  # a frozen dataclass: values in field order
            found = dict(zip(self.names, state, strict=False))
        else:  # (None, slots) or a plain __dict__
            slots = state[1] if isinstance(state, tuple) else state
            found = dict(slots or {})
        self.fields = {**self.defaults, **found}


class _V3Unpickler(pickle.Unpickler):
    """Reads the classes of `_V3_CLASSES` as `_Pickled` records and refuses any other
    global, so a pickle can run no code and needs no core class to exist."""

    def find_class(self, module: str, name: str) -> Any:
        known = _V3_CLASSES.get((module, name))
        if known is None:
            raise pickle.UnpicklingError(f"{module}.{name} is not part of a snapshot")
        kind, names, defaults = known
        return type(kind, (_Pickled,), {"kind": kind, "names": names, "defaults": defaults})


def _from_pickle(blob: bytes) -> Doc:
    """Format 3 → 4. This is the only place a pickle is read: the stores of every release
    before format 4 wrote their snapshots with pickle, and those files must load once more
    (then they are written anew as JSON: storage.JournalStore.rewrite_upgraded). The pickle
    is read into plain records, never into the core's classes (`_V3Unpickler`): renaming
    one does not break it, and a pickle can run no code."""
    try:
        state = _V3Unpickler(io.BytesIO(blob)).load()
    except Exception as exc:  # a damaged pickle raises nearly anything
        raise SnapshotUnreadable(f"a damaged pickled snapshot (format 3): "
                                 f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(state, _Pickled) or state.kind != "FleetState":
        raise SnapshotUnreadable("a pickled snapshot (format 3) that holds no FleetState")
    s = state.fields
    tags = {"Route": "route", "NodeWindow": "window", "LaneWindow": "window",
            "IdleAgv": "idle", "Closure": "closure"}

    def tagged(data: Any) -> Doc:
        if isinstance(data, _Pickled):
            return {tags[data.kind]: _v3_plain(data)}
        return {"data": _v3_plain(data)}

    def event(e: _Pickled) -> Doc:
        return {"id": e.fields["id"], "type": e.fields["type"],
                "data": tagged(e.fields["data"])}

    # Format 4 keeps format 3's field names, so most of it is the pickle's content as
    # plain data; what differs is spelled out here.
    return {
        **{name: _v3_plain(s[name]) for name in _V3_CLASSES[("app.core.journal",
                                                             "FleetState")][1]},
        "format": _FIRST_JSON,
        "windows": [tagged(w)["window"] for w in s["windows"]],
        "events": [event(e) for e in s["events"]],
    }


def _v3_plain(x: Any) -> Any:
    """Format-3 content as format-4 plain data: records as dicts of their fields (a step
    as a list), tuples as lists, sets as sorted lists, a closure's node → window dict
    (integer keys) as pairs, and the windows in an event or the table tagged by kind."""
    if isinstance(x, _Pickled):
        if x.kind == "Step":
            return [_v3_plain(x.fields[n]) for n in x.names]
        if x.kind in ("NodeWindow", "LaneWindow"):
            return {"node" if x.kind == "NodeWindow" else "lane":
                    {n: _v3_plain(x.fields[n]) for n in x.names}}
        out = {n: _v3_plain(x.fields[n]) for n in x.names}
        if x.kind == "Closure":
            out["nodes"] = [[node, window] for node, window in x.fields["nodes"].items()]
        return out
    if isinstance(x, (list, tuple)):
        return [_v3_plain(v) for v in x]
    if isinstance(x, (set, frozenset)):
        return sorted(_v3_plain(v) for v in x)
    if isinstance(x, dict):
        return {k: _v3_plain(v) for k, v in x.items()}
    return x


#: The pickle's format, and the first JSON one (what `_from_pickle` makes of a pickle).
_PICKLED = 3
_FIRST_JSON = 4

#: Format n → n + 1, one function per older JSON format (none yet: the next change of the
#: document adds `4: _from_4`, taking a format-4 document to format 5, and bumps
#: SNAPSHOT_FORMAT), so that a file of any format comes up step by step.
_UPGRADES: dict[int, Callable[[Doc], Doc]] = {}
