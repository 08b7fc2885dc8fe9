"""Independent conflict and kinematics checker, for tests only.

Written from ``docs/planning-model.md`` (§1 map, §2 kinematics, §4 conflicts) alone and
deliberately imports nothing from ``app``: it exists to catch bugs in the planner, so it must
not share the planner's code. Everything works on plain data:

* a map: :class:`PlainMap` (``nodes: {id: (x, y)}``, ``arcs: {(u, v): length}``, directed; a
  two-way lane is both ``(u, v)`` and ``(v, u)``, its lane is ``frozenset({u, v})``), or a
  mapping with keys ``"nodes"`` and ``"arcs"``, or a ``(nodes, arcs)`` pair;
* a profile: :class:`Profile` or a dict with ``v``, ``a``, ``d``, ``t_r``, ``c`` (aliases:
  ``speed``, ``accel``, ``decel``, ``rotation_time``, ``clearance``);
* a route: ``{"agv_id", "start_time", "steps": [{"node", "atime", "dtime", "tNode",
  "heading_in", "heading_out"}]}`` with headings in degrees counter-clockwise from +x;
* other holders: ``{"holder", "node", "start", "end"}`` (exact windows, no clearance added);
* presence and held windows for :func:`uncovered_presence`: ``(holder, node, start, end)``.

Simple, quadratic and explicit on purpose.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

EPS = 1e-6
"""Time tolerance of §4 (s)."""

STRAIGHT_DEG = 1.0
"""A heading change below this counts as straight on (§1)."""

HEADING_TOL_DEG = 1e-6
"""How closely a reported heading must match its arc's direction."""

INF = math.inf

NodeId = Hashable
Arc = tuple[NodeId, NodeId]
NodeWindow = tuple[NodeId, float, float]
"""``(node, start, end)``"""
LaneWindow = tuple[NodeId, NodeId, float, float]
"""``(u, v, start, end)``: on the lane ``{u, v}`` in direction ``u → v``."""
Route = Mapping[str, Any]
Holder = Mapping[str, Any]


# --------------------------------------------------------------------------- plain data


@dataclass
class PlainMap:
    """Nodes with coordinates and directed arcs with lengths."""

    nodes: Mapping[Any, tuple[float, float]]
    arcs: Mapping[tuple[Any, Any], float]
    _out: dict[NodeId, list[NodeId]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._out = {n: [] for n in self.nodes}
        for u, v in self.arcs:
            if u not in self.nodes or v not in self.nodes:
                raise ValueError(f"arc {(u, v)} uses an unknown node")
            self._out[u].append(v)

    def successors(self, u: NodeId) -> list[NodeId]:
        return self._out.get(u, [])

    def heading(self, u: NodeId, v: NodeId) -> float:
        """Direction of the arc ``u → v`` in degrees in [0, 360)."""
        (x1, y1), (x2, y2) = self.nodes[u], self.nodes[v]
        return norm_deg(math.degrees(math.atan2(y2 - y1, x2 - x1)))


def as_map(graph: Any) -> PlainMap:
    """Accept a :class:`PlainMap`, ``{"nodes", "arcs"}`` mapping, ``(nodes, arcs)`` or any
    object with ``nodes`` and ``arcs`` attributes."""
    if isinstance(graph, PlainMap):
        return graph
    if isinstance(graph, Mapping):
        return PlainMap(dict(graph["nodes"]), dict(graph["arcs"]))
    if isinstance(graph, tuple) and len(graph) == 2:
        return PlainMap(dict(graph[0]), dict(graph[1]))
    return PlainMap(dict(graph.nodes), dict(graph.arcs))


def grid_map(
    rows: int,
    cols: int,
    spacing: float = 1.0,
    blocked_nodes: Iterable[int] = (),
) -> PlainMap:
    """The §1 grid: nodes ``1 … rows·cols`` row-major from the top-left, 4-connected, two-way.

    Node ``n`` is at ``x = ((n-1) % cols)·L``, ``y = (rows-1-(n-1)//cols)·L``.
    """
    blocked = set(blocked_nodes)
    ids = [n for n in range(1, rows * cols + 1) if n not in blocked]
    nodes: dict[NodeId, tuple[float, float]] = {}
    arcs: dict[Arc, float] = {}
    for n in ids:
        r, c = divmod(n - 1, cols)
        nodes[n] = (c * spacing, (rows - 1 - r) * spacing)
        east = n + 1 if c + 1 < cols else None
        south = n + cols if r + 1 < rows else None
        for m in (east, south):
            if m is not None and m not in blocked:
                arcs[(n, m)] = spacing
                arcs[(m, n)] = spacing
    return PlainMap(nodes, arcs)


_PROFILE_KEYS: dict[str, tuple[str, ...]] = {
    "v": ("v", "speed", "cruise_speed"),
    "a": ("a", "accel", "acceleration"),
    "d": ("d", "decel", "deceleration"),
    "t_r": ("t_r", "rotation_time", "t_rot"),
    "c": ("c", "clearance"),
}


@dataclass(frozen=True)
class Profile:
    """§2 vehicle profile. ``a``/``d`` of ``None`` mean instantaneous speed change."""

    v: float
    a: float | None
    d: float | None
    t_r: float
    c: float

    @classmethod
    def coerce(cls, profile: Profile | Mapping[str, Any]) -> Profile:
        if isinstance(profile, Profile):
            return profile
        values: dict[str, Any] = {}
        for name, keys in _PROFILE_KEYS.items():
            found = [k for k in keys if k in profile]
            if not found:
                if name in ("a", "d"):
                    values[name] = None
                    continue
                raise KeyError(f"profile lacks {name!r} (any of {keys})")
            values[name] = profile[found[0]]
        return cls(
            v=float(values["v"]),
            a=None if values["a"] is None else float(values["a"]),
            d=None if values["d"] is None else float(values["d"]),
            t_r=float(values["t_r"]),
            c=float(values["c"]),
        )


# --------------------------------------------------------------------------- primitives


def norm_deg(h: float) -> float:
    h = h % 360.0
    return 0.0 if h >= 360.0 - 1e-9 else h


def turn_angle(h1: float, h2: float) -> float:
    """Unsigned angle between two headings, in [0, 180]."""
    diff = abs(h1 - h2) % 360.0
    return min(diff, 360.0 - diff)


def rotation_time(profile: Profile | Mapping[str, Any], theta: float) -> float:
    """``t_r · θ / 90°``; a change under 1° is straight on and costs nothing."""
    p = Profile.coerce(profile)
    return 0.0 if theta < STRAIGHT_DEG else p.t_r * theta / 90.0


def arc_time(
    profile: Profile | Mapping[str, Any],
    length: float,
    start_stopped: bool,
    end_stopped: bool,
) -> float | None:
    """§2 arc time, or ``None`` when the combination is infeasible on this length."""
    p = Profile.coerce(profile)
    v = p.v
    inv_a = 0.0 if p.a is None else 1.0 / p.a
    inv_d = 0.0 if p.d is None else 1.0 / p.d
    l_a = v * v * inv_a / 2.0 if start_stopped else 0.0
    l_d = v * v * inv_d / 2.0 if end_stopped else 0.0
    if length >= l_a + l_d - 1e-12:  # trapezoid (or constant speed)
        t = length / v
        if start_stopped:
            t += v * inv_a / 2.0
        if end_stopped:
            t += v * inv_d / 2.0
        return t
    if start_stopped and end_stopped:  # triangular: never reaches v
        v_p = math.sqrt(2.0 * length / (inv_a + inv_d))
        return v_p * (inv_a + inv_d)
    # too short to reach v from a stop (and leave at v), or to brake from v to a stop
    return None


def overlaps(s1: float, e1: float, s2: float, e2: float) -> bool:
    """§4: open intervals with tolerance."""
    return s1 < e2 - EPS and s2 < e1 - EPS


def order_reversed(s1: float, e1: float, s2: float, e2: float) -> bool:
    """Same-direction lane windows that leave in the other order than they entered."""
    return (s1 < s2 - EPS and e1 > e2 + EPS) or (s2 < s1 - EPS and e2 > e1 + EPS)


def _fmt(t: float | None) -> str:
    if t is None:
        return "None"
    if math.isinf(t):
        return "inf" if t > 0 else "-inf"
    return f"{t:.6g}"


# --------------------------------------------------------------------------- kinematics


def check_route_kinematics(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    route: Route,
    start_heading: float | None = None,
) -> list[str]:
    """Every violation of §1/§2 in one route, as readable strings (empty list = fine)."""
    g = as_map(graph)
    p = Profile.coerce(profile)
    agv = route.get("agv_id", "?")
    steps: Sequence[Mapping[str, Any]] = route["steps"]
    errors: list[str] = []

    def err(i: int, msg: str) -> None:
        node = steps[i]["node"] if 0 <= i < len(steps) else "?"
        errors.append(f"{agv} step {i} (node {node}): {msg}")

    if not steps:
        return [f"{agv}: route has no steps"]
    if abs(float(steps[0]["atime"]) - float(route["start_time"])) > EPS:
        err(0, f"atime {_fmt(steps[0]['atime'])} != start_time {_fmt(route['start_time'])}")
    if not steps[0]["tNode"]:
        err(0, "start step must be stopped (tNode True)")

    last = len(steps) - 1
    for i, st in enumerate(steps):
        if st["node"] not in g.nodes:
            err(i, "unknown node")
            continue
        atime, dtime, stopped = st["atime"], st["dtime"], bool(st["tNode"])
        if i == last:
            if dtime is not None:
                err(i, f"goal dtime must be None, got {_fmt(dtime)}")
            if not stopped:
                err(i, "goal step must be stopped (tNode True)")
        elif dtime is None:
            err(i, "dtime None before the goal")
        elif stopped:
            if dtime < atime - EPS:
                err(i, f"dtime {_fmt(dtime)} < atime {_fmt(atime)}")
        elif abs(dtime - atime) > EPS:
            err(i, f"passing at speed but atime {_fmt(atime)} != dtime {_fmt(dtime)}")

        # Headings: reported ones must equal the arc directions.
        arc_in = arc_out = None
        if i > 0 and (steps[i - 1]["node"], st["node"]) in g.arcs:
            arc_in = g.heading(steps[i - 1]["node"], st["node"])
            if st["heading_in"] is None:
                err(i, "heading_in missing")
            elif turn_angle(st["heading_in"], arc_in) > HEADING_TOL_DEG:
                err(i, f"heading_in {st['heading_in']} != arc direction {arc_in:.6g}")
        if i < last and (st["node"], steps[i + 1]["node"]) in g.arcs:
            arc_out = g.heading(st["node"], steps[i + 1]["node"])
            if st["heading_out"] is None:
                err(i, "heading_out missing")
            elif turn_angle(st["heading_out"], arc_out) > HEADING_TOL_DEG:
                err(i, f"heading_out {st['heading_out']} != arc direction {arc_out:.6g}")
        h_in, h_out = st["heading_in"], st["heading_out"]
        if (
            i == last
            and h_out is not None
            and h_in is not None
            and turn_angle(h_out, h_in) >= STRAIGHT_DEG
        ):
            err(i, "goal heading_out given and different from heading_in")

        # Turns: only where stopped, and the stop lasts at least the rotation.
        if i == 0:
            if (
                start_heading is not None
                and h_in is not None
                and turn_angle(start_heading, h_in) > HEADING_TOL_DEG
            ):
                err(i, f"heading_in {h_in} != given start heading {start_heading}")
            ref_in = start_heading
        else:
            ref_in = arc_in if arc_in is not None else st["heading_in"]
        out = arc_out if arc_out is not None else st["heading_out"]
        if i < last and ref_in is not None and out is not None:
            theta = turn_angle(ref_in, out)
            if not stopped and theta >= STRAIGHT_DEG:
                err(i, f"turn of {theta:.6g}° without stopping (tNode False)")
            if stopped and dtime is not None:
                need = rotation_time(p, theta)
                if dtime - atime < need - EPS:
                    err(
                        i,
                        f"stop of {_fmt(dtime - atime)} s shorter than rotation "
                        f"{need:.6g} s for {theta:.6g}°",
                    )

    # Arcs and arc times.
    for i in range(last):
        u, w = steps[i]["node"], steps[i + 1]["node"]
        if (u, w) not in g.arcs:
            err(i, f"no arc {u} -> {w}")
            continue
        s_stop, e_stop = bool(steps[i]["tNode"]), bool(steps[i + 1]["tNode"])
        t = arc_time(p, g.arcs[(u, w)], s_stop, e_stop)
        kind = f"{'stopped' if s_stop else 'moving'} -> {'stopped' if e_stop else 'moving'}"
        if t is None:
            err(i, f"arc {u} -> {w} (L={g.arcs[(u, w)]}) infeasible as {kind}")
            continue
        if steps[i]["dtime"] is None:
            continue
        got = float(steps[i + 1]["atime"]) - float(steps[i]["dtime"])
        if abs(got - t) > EPS:
            err(i, f"arc {u} -> {w} {kind} takes {_fmt(got)} s, expected {t:.6g} s")
    return errors


# --------------------------------------------------------------------------- windows


def route_windows(
    profile: Profile | Mapping[str, Any], route: Route
) -> tuple[list[NodeWindow], list[LaneWindow]]:
    """§4 windows of one route: node ``[atime − c, dtime + c]`` (start from ``start_time``,
    goal to +inf) and lane ``[dtime(u), atime(v)]`` with direction ``(u, v)``.

    An optional ``"held_from"`` key (a number, ``-inf`` allowed; ``None`` or absent: the
    start time) is where the start window begins: the vehicle stood at its start before it
    leaves, and its previous window there began then (idle since, all along, parked)."""
    c = Profile.coerce(profile).c
    steps = route["steps"]
    held_from = route.get("held_from")
    start_begin = float(route["start_time"] if held_from is None else held_from)
    node_windows: list[NodeWindow] = []
    lane_windows: list[LaneWindow] = []
    last = len(steps) - 1
    for i, st in enumerate(steps):
        start = start_begin if i == 0 else float(st["atime"]) - c
        end = INF if i == last or st["dtime"] is None else float(st["dtime"]) + c
        node_windows.append((st["node"], start, end))
        if i > 0:
            prev = steps[i - 1]
            lane_windows.append(
                (prev["node"], st["node"], float(prev["dtime"]), float(st["atime"]))
            )
    return node_windows, lane_windows


def holder_windows(
    profile: Profile | Mapping[str, Any],
    routes: Iterable[Route],
    holders: Iterable[Holder] = (),
) -> tuple[list[tuple[str, NodeWindow, str]], list[tuple[str, LaneWindow, str]]]:
    """All windows tagged ``(holder, window, label)``.

    Routes of one ``agv_id`` are taken in ``start_time`` order: a route replaced by the next
    one holds its goal only until the next route's start time (§4).
    """
    by_agv: dict[str, list[Route]] = {}
    for r in routes:
        by_agv.setdefault(str(r["agv_id"]), []).append(r)
    nodes: list[tuple[str, NodeWindow, str]] = []
    lanes: list[tuple[str, LaneWindow, str]] = []
    for agv, seq in by_agv.items():
        seq = sorted(seq, key=lambda r: float(r["start_time"]))
        for k, r in enumerate(seq):
            # Mixed fleets: a route may carry its vehicle's own profile ("profile").
            nw, lw = route_windows(r.get("profile") or profile, r)
            if k + 1 < len(seq) and nw:
                node, s, _ = nw[-1]
                nw[-1] = (node, s, float(seq[k + 1]["start_time"]))
            label = f"route#{k}" + (f"@{_profile_key(r['profile'])}" if r.get("profile")
                                    else "")
            nodes += [(agv, w, label) for w in nw]
            lanes += [(agv, w, label) for w in lw]
    for h in holders:
        nodes.append((str(h["holder"]), (h["node"], float(h["start"]), float(h["end"])), "hold"))
    return nodes, lanes


def find_conflicts(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    routes: Iterable[Route],
    holders: Iterable[Holder] = (),
) -> list[str]:
    """Every §4 conflict between two distinct holders (empty list = conflict-free).

    Messages start with ``"node conflict"``, ``"head-on conflict"`` or
    ``"overtaking conflict"``. ``graph`` is accepted for symmetry; lanes are identified by
    ``frozenset({u, v})``.
    """
    nodes, lanes = holder_windows(profile, routes, holders)
    out: list[str] = []
    for i in range(len(nodes)):
        h1, (n1, s1, e1), l1 = nodes[i]
        for j in range(i + 1, len(nodes)):
            h2, (n2, s2, e2), l2 = nodes[j]
            if h1 == h2 or n1 != n2:
                continue
            if overlaps(s1, e1, s2, e2):
                out.append(
                    f"node conflict at {n1}: {h1} {l1} [{_fmt(s1)}, {_fmt(e1)}] vs "
                    f"{h2} {l2} [{_fmt(s2)}, {_fmt(e2)}]"
                )
    for i in range(len(lanes)):
        h1, (u1, v1, s1, e1), l1 = lanes[i]
        for j in range(i + 1, len(lanes)):
            h2, (u2, v2, s2, e2), l2 = lanes[j]
            if h1 == h2 or frozenset((u1, v1)) != frozenset((u2, v2)):
                continue
            desc = (
                f"{h1} {l1} {u1}->{v1} [{_fmt(s1)}, {_fmt(e1)}] vs "
                f"{h2} {l2} {u2}->{v2} [{_fmt(s2)}, {_fmt(e2)}]"
            )
            if (u1, v1) == (v2, u2):
                if overlaps(s1, e1, s2, e2):
                    out.append(f"head-on conflict on lane {{{u1}, {v1}}}: {desc}")
            elif _vehicle(l1) != _vehicle(l2):
                # Mixed fleets (planning-model.md, "Mixed fleets"): vehicles of different
                # profiles never share a lane in one direction at the same time — a fast
                # follower would close in on a slow leader between the nodes.
                if overlaps(s1, e1, s2, e2):
                    out.append(f"following conflict on lane {{{u1}, {v1}}} (different "
                               f"profiles): {desc}")
            elif order_reversed(s1, e1, s2, e2):
                out.append(f"overtaking conflict on lane {{{u1}, {v1}}}: {desc}")
    return out


def _profile_key(profile: Profile | Mapping[str, Any]) -> str:
    p = Profile.coerce(profile)
    return f"v={p.v},a={p.a},d={p.d},tr={p.t_r},c={p.c}"


def _vehicle(label: str) -> str:
    """The profile part of a window's label ('' : the map's)."""
    return label.partition("@")[2]


# --------------------------------------------------------------------------- presence


Span = tuple[Any, NodeId, float, float]
"""``(holder, node, start, end)``; ``start`` may be -inf, ``end`` +inf."""


def _union(spans: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted disjoint union of closed intervals; ones that touch (within EPS) are joined."""
    merged: list[tuple[float, float]] = []
    for s, e in sorted(spans):
        if merged and s <= merged[-1][1] + EPS:
            merged[-1] = (merged[-1][0], max(merged[-1][1], e))
        else:
            merged.append((s, e))
    return merged


def uncovered_presence(presence: Iterable[Span], windows: Iterable[Span]) -> list[str]:
    """Every stretch of time a vehicle stands at a node without holding it (empty = fine).

    ``presence``: ``(holder, node, start, end)`` intervals during which that vehicle
    physically stands at that node (``start == end``: it passes at that instant);
    ``windows``: ``(holder, node, start, end)`` node windows held. Each presence interval
    must lie in the union of the same holder's own windows at the same node (§4: a vehicle
    standing at a node always holds it); gaps up to EPS are ignored, -inf/+inf allowed.
    Messages start with ``"uncovered presence"``.
    """
    own: dict[tuple[str, NodeId], list[tuple[float, float]]] = {}
    for holder, node, start, end in windows:
        own.setdefault((str(holder), node), []).append((float(start), float(end)))
    held = {key: _union(spans) for key, spans in own.items()}
    out: list[str] = []
    for holder, node, start, end in presence:
        s, e = float(start), float(end)
        spans = held.get((str(holder), node), [])
        where = f"{holder} at node {node} on [{_fmt(s)}, {_fmt(e)}]"
        if e < s - EPS:
            out.append(f"uncovered presence: {where}: the interval ends before it starts")
            continue
        if not e - s > EPS:  # an instant (or both ends the same infinity)
            if not any(ws - EPS <= s and e <= we + EPS for ws, we in spans):
                out.append(f"uncovered presence: {where}: not held by {holder} then")
            continue
        gaps: list[tuple[float, float]] = []
        cursor = s
        for ws, we in spans:
            if we <= cursor + EPS:
                continue  # ends before the part still to cover
            if ws >= e - EPS:
                break  # starts after the presence ends
            if ws > cursor + EPS:
                gaps.append((cursor, ws))
            cursor = we
            if cursor >= e - EPS:
                break
        if cursor < e - EPS:
            gaps.append((cursor, e))
        for a, b in gaps:
            out.append(
                f"uncovered presence: {where}: not held by {holder} on [{_fmt(a)}, {_fmt(b)}]"
            )
    return out


# --------------------------------------------------------------------------- remaining part


def check_remaining_kinematics(
    graph: Any,
    profile: Profile | Mapping[str, Any],
    route: Route,
    first: int,
    last: int | None = None,
    start_heading: float | None = None,
) -> list[str]:
    """:func:`check_route_kinematics` restricted to the part of a route still to drive:
    the problems of steps ``first … last − 1`` and of the arcs leaving them (so the arc
    into ``last`` is checked, ``last``'s departure is not: behind it the route has no
    finite times), or of every step from ``first`` on when ``last`` is None. Problems of
    earlier steps (the past: the arc into ``first``, a departure that did not happen as
    planned) are left out."""
    prefix = f"{route.get('agv_id', '?')} step "
    kept: list[str] = []
    for msg in check_route_kinematics(graph, profile, route, start_heading):
        if not msg.startswith(prefix):
            kept.append(msg)  # not about one step (e.g. no steps at all)
            continue
        index = int(msg[len(prefix):].split(" ", 1)[0])
        if index < first or (last is not None and index >= last):
            continue
        kept.append(msg)
    return kept
