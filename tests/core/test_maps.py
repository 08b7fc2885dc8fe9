"""Maps, the MovingAI loader and the profile rules: bad input is refused with a reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.core import (
    ArcSpec,
    InvalidMap,
    InvalidProfile,
    NodeSpec,
    UnknownNode,
    VehicleProfile,
    WarehouseMap,
    grid_map,
    load_movingai,
    parse_movingai,
)

SHARED_MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"


def test_grid_numbering_and_coordinates() -> None:
    g = grid_map(8, 8, spacing=2.0)
    i = g.index(1)
    assert (g.xs[i], g.ys[i]) == (0.0, 14.0)
    j = g.index(64)
    assert (g.xs[j], g.ys[j]) == (14.0, 0.0)
    assert g.node_count == 64 and g.arc_count == 2 * 2 * 7 * 8


def test_grid_blocked_and_one_way() -> None:
    g = grid_map(8, 8, blocked_nodes=[20], blocked_arcs=[(3, 4)], one_way_arcs=[(9, 10)])
    with pytest.raises(UnknownNode, match="blocked"):
        g.index(20)
    assert g.arc_between(g.index(3), g.index(4)) is None
    assert g.arc_between(g.index(4), g.index(3)) is None
    assert g.arc_between(g.index(9), g.index(10)) is not None
    assert g.arc_between(g.index(10), g.index(9)) is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"blocked_arcs": [(1, 3)]}, "not grid neighbours"),
        ({"blocked_nodes": [65]}, "nodes 1 … 64"),
        ({"one_way_arcs": [(1, 2), (2, 1)]}, "both directions"),
    ],
)
def test_grid_errors(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(InvalidMap, match=message):
        grid_map(8, 8, **kwargs)  # type: ignore[arg-type]


def test_graph_errors_name_the_problem() -> None:
    nodes = [NodeSpec("A", 0, 0), NodeSpec("B", 3, 4)]
    with pytest.raises(InvalidMap, match="duplicate node id 'A'"):
        WarehouseMap.from_specs([*nodes, NodeSpec("A", 1, 1)], [])
    with pytest.raises(InvalidMap, match="names node 'C'"):
        WarehouseMap.from_specs(nodes, [ArcSpec("A", "C")])
    with pytest.raises(InvalidMap, match="length must be positive"):
        WarehouseMap.from_specs(nodes, [ArcSpec("A", "B", -1.0)])
    with pytest.raises(InvalidMap, match="shorter than the straight line"):
        WarehouseMap.from_specs(nodes, [ArcSpec("A", "B", 4.0)])
    g = WarehouseMap.from_specs(nodes, [ArcSpec("A", "B")])
    assert g.arcs[0].length == pytest.approx(5.0) and g.arc_count == 2
    assert g.arcs[0].lane == g.arcs[1].lane


def test_profile_clearance_rule_says_what_works() -> None:
    with pytest.raises(InvalidProfile, match=r"clearance ≥ 1 s"):
        VehicleProfile(1.0, 0.5, 0.5, 1.5, 0.5)
    with pytest.raises(InvalidProfile, match="clearance must be > 0"):
        VehicleProfile(1.0, None, None, 0.0, 0.0)
    VehicleProfile(1.0, 0.5, 0.5, 1.5, 1.0)


def test_movingai_text() -> None:
    text = "type octile\nheight 2\nwidth 3\nmap\n..@\n.T.\n"
    g = parse_movingai(text)
    assert g.kind == "grid" and g.rows == 2 and g.cols == 3
    assert sorted(g.node_ids) == [1, 2, 4, 6]  # (2,0) and (1,1) blocked
    assert g.arc_between(g.index(1), g.index(4)) is not None


def test_movingai_file() -> None:
    path = SHARED_MAPS / "warehouse-10-20-10-2-1.map"
    if not path.exists():
        pytest.skip("../shared/maps is not beside this checkout")
    g = load_movingai(path)
    assert (g.cols, g.rows) == (161, 63)
    assert g.node_count == 5699


def test_movingai_bad_header() -> None:
    with pytest.raises(InvalidMap, match="height"):
        parse_movingai("type octile\nmap\n..\n")


def test_resolve_takes_a_client_s_spelling_of_a_node_id() -> None:
    """`WarehouseMap.resolve`: the map's own id, exactly or `"12"` ↔ `12` (query strings
    carry only text), on grids and graphs alike; unknown ids raise UnknownNode."""
    grid = grid_map(3, 3)
    assert [grid.resolve(x) for x in (5, "5", " 5 ")] == [5, 5, 5]
    graph = WarehouseMap.from_specs(
        [NodeSpec("12", 0.0, 0.0), NodeSpec(7, 1.0, 0.0)],
        [ArcSpec("12", 7, 1.0, True)])
    assert [graph.resolve(x) for x in ("12", 12, 7, "7")] == ["12", "12", 7, 7]
    for bad in ("13", 99, "x" * 30):
        with pytest.raises(UnknownNode):
            graph.resolve(bad)
