"""VDA LIF 1.x (Layout Interchange Format) layouts as graph maps.

A LIF document holds `layouts[]`, each with `nodes[]` (`nodeId`, `nodePosition.x/.y`,
`vehicleTypeNodeProperties[]`) and `edges[]` (`edgeId`, `startNodeId`, `endNodeId`,
`vehicleTypeEdgeProperties[]`), and `stations[]` (`interactionNodeIds`). One layout and one
vehicle type are taken: an edge (or node) whose properties list vehicle types but not this
one is not for it; edges with no properties are for every type. An edge and its reverse
become one two-way lane, an edge alone a one-way lane; a lane's length is the distance of
its end nodes (trajectories are not read). Stations' interaction nodes are the map's
stations. Every problem is an InvalidMap naming the field at fault, `lif.layouts[0]
.edges[3].endNodeId` style.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from app.core.errors import InvalidMap
from app.core.graph import ArcSpec, NodeSpec

__all__ = ["LifLayout", "parse_lif"]


@dataclass(frozen=True, slots=True)
class LifLayout:
    layout_id: str
    nodes: list[NodeSpec]
    arcs: list[ArcSpec]
    stations: list[str]  # node ids


def _field(obj: Any, key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(obj, Mapping):
        raise InvalidMap(f"{where}: expected an object")
    if key not in obj:
        raise InvalidMap(f"{where}.{key}: missing")
    value = obj[key]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise InvalidMap(f"{where}.{key}: expected a finite number, got {value!r}")
        return float(value)
    if not isinstance(value, kind) or isinstance(value, bool):
        names: dict[object, str] = {str: "a string", list: "a list", dict: "an object"}
        want = names.get(kind, "a value")
        raise InvalidMap(f"{where}.{key}: expected {want}, got {value!r}")
    return value


def _for_type(item: Mapping[str, Any], key: str, where: str, vehicle_type: str | None
              ) -> bool:
    props = item.get(key)
    if props is None or vehicle_type is None:
        return True
    if not isinstance(props, Sequence) or isinstance(props, str):
        raise InvalidMap(f"{where}.{key}: expected a list")
    if not props:
        return True
    return any(isinstance(p, Mapping) and p.get("vehicleTypeId") == vehicle_type
               for p in props)


def _vehicle_types(layout: Mapping[str, Any]) -> set[str]:
    found: set[str] = set()
    for key, props in (("edges", "vehicleTypeEdgeProperties"),
                       ("nodes", "vehicleTypeNodeProperties")):
        for item in layout.get(key) or ():
            for p in (item.get(props) or ()) if isinstance(item, Mapping) else ():
                if isinstance(p, Mapping) and isinstance(p.get("vehicleTypeId"), str):
                    found.add(p["vehicleTypeId"])
    return found


def parse_lif(doc: Mapping[str, Any], layout_id: str | None = None,
              vehicle_type: str | None = None) -> LifLayout:
    layouts = _field(doc, "layouts", "lif", list)
    if not layouts:
        raise InvalidMap("lif.layouts: the document has no layout")
    ids = [lay.get("layoutId") if isinstance(lay, Mapping) else None for lay in layouts]
    if layout_id is None:
        if len(layouts) > 1:
            raise InvalidMap(f"layout_id: the document has {len(layouts)} layouts "
                             f"({', '.join(map(str, ids))}): say which")
        index = 0
    elif layout_id in ids:
        index = ids.index(layout_id)
    else:
        raise InvalidMap(f"layout_id: no layout {layout_id!r} in lif.layouts "
                         f"(there are: {', '.join(map(str, ids))})")
    where = f"lif.layouts[{index}]"
    layout = layouts[index]
    types = _vehicle_types(layout)
    if vehicle_type is not None and types and vehicle_type not in types:
        raise InvalidMap(f"vehicle_type_id: {vehicle_type!r} is not a vehicle type of layout "
                         f"{ids[index]!r} (its types: {', '.join(sorted(types))})")
    nodes: dict[str, NodeSpec] = {}
    for i, node in enumerate(_field(layout, "nodes", where, list)):
        at = f"{where}.nodes[{i}]"
        node_id = _field(node, "nodeId", at, str)
        if node_id in nodes:
            raise InvalidMap(f"{at}.nodeId: {node_id!r} appears twice")
        pos = _field(node, "nodePosition", at, dict)
        x = _field(pos, "x", f"{at}.nodePosition", float)
        y = _field(pos, "y", f"{at}.nodePosition", float)
        if _for_type(node, "vehicleTypeNodeProperties", at, vehicle_type):
            nodes[node_id] = NodeSpec(node_id, x, y)
    if not nodes:
        raise InvalidMap(f"{where}.nodes: no node is for vehicle type {vehicle_type!r}")
    directed: dict[tuple[str, str], str] = {}
    for i, edge in enumerate(_field(layout, "edges", where, list)):
        at = f"{where}.edges[{i}]"
        tail = _field(edge, "startNodeId", at, str)
        head = _field(edge, "endNodeId", at, str)
        for key, node_id in (("startNodeId", tail), ("endNodeId", head)):
            if node_id not in nodes and not any(
                    isinstance(n, Mapping) and n.get("nodeId") == node_id
                    for n in layout["nodes"]):
                raise InvalidMap(f"{at}.{key}: {node_id!r} is not a node of the layout")
        if tail == head:
            raise InvalidMap(f"{at}: an edge from {tail!r} to itself")
        if (_for_type(edge, "vehicleTypeEdgeProperties", at, vehicle_type)
                and tail in nodes and head in nodes):
            directed.setdefault((tail, head), at)
    arcs: list[ArcSpec] = []
    for (tail, head) in directed:
        if (head, tail) in directed and (head, tail) < (tail, head):
            continue  # the pair's lane was added with its first direction
        arcs.append(ArcSpec(tail, head, None, (head, tail) in directed))
    stations: list[str] = []
    for i, station in enumerate(layout.get("stations") or ()):
        at = f"{where}.stations[{i}]"
        for node_id in _field(station, "interactionNodeIds", at, list):
            if node_id in nodes and node_id not in stations:
                stations.append(node_id)
    return LifLayout(str(ids[index]), list(nodes.values()), arcs, stations)
