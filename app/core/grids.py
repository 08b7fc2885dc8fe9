"""Grid maps: the paper's Fig. 1 numbering, and MovingAI `.map` files as grids (§1).

Node `n` (1 … rows·cols, row-major from the top-left) sits at column `(n-1) % cols`, row
`(n-1) // cols`, at `x = c·L`, `y = (rows-1-r)·L`: row 0 is the top, north is +y.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from app.core.errors import InvalidMap
from app.core.graph import ArcSpec, NodeSpec, WarehouseMap

__all__ = ["MAX_GRID_CELLS", "grid_map", "load_movingai", "parse_movingai"]

MAX_GRID_CELLS = 4_000_000


def grid_map(
    rows: int,
    cols: int,
    spacing: float = 1.0,
    blocked_nodes: Iterable[int] = (),
    blocked_arcs: Iterable[tuple[int, int]] = (),
    one_way_arcs: Iterable[tuple[int, int]] = (),
) -> WarehouseMap:
    """A 4-connected grid. `blocked_arcs` removes a connection both ways; `one_way_arcs`
    `[(a, b)]` keeps only `a → b`."""
    if rows < 1 or cols < 1:
        raise InvalidMap(f"a grid needs rows ≥ 1 and cols ≥ 1, got {rows} × {cols}")
    if rows * cols > MAX_GRID_CELLS:
        raise InvalidMap(f"a grid may have at most {MAX_GRID_CELLS} cells, got {rows * cols}")
    if not spacing > 0:
        raise InvalidMap(f"grid spacing must be positive, got {spacing}")
    count = rows * cols

    def check(node: int, what: str) -> int:
        if isinstance(node, bool) or not isinstance(node, int) or not 1 <= node <= count:
            raise InvalidMap(f"{what} names node {node!r}, but the grid has nodes 1 … {count}")
        return node

    blocked = {check(n, "blocked_nodes") for n in blocked_nodes}
    if len(blocked) == count:
        raise InvalidMap("every node of the grid is blocked")

    def neighbours(a: int, b: int, what: str) -> tuple[int, int]:
        check(a, what)
        check(b, what)
        ra, ca = divmod(a - 1, cols)
        rb, cb = divmod(b - 1, cols)
        if abs(ra - rb) + abs(ca - cb) != 1:
            raise InvalidMap(f"{what} [{a}, {b}]: nodes {a} and {b} are not grid neighbours")
        for n in (a, b):
            if n in blocked:
                raise InvalidMap(f"{what} [{a}, {b}]: node {n} is blocked")
        return (min(a, b), max(a, b))

    removed = {neighbours(a, b, "blocked_arcs") for a, b in blocked_arcs}
    one_way: dict[tuple[int, int], tuple[int, int]] = {}
    for a, b in one_way_arcs:
        key = neighbours(a, b, "one_way_arcs")
        if key in removed:
            raise InvalidMap(f"one_way_arcs [{a}, {b}] is also in blocked_arcs")
        if key in one_way and one_way[key] != (a, b):
            raise InvalidMap(f"one_way_arcs gives both directions of [{a}, {b}]")
        one_way[key] = (a, b)

    nodes = [
        NodeSpec(n, ((n - 1) % cols) * spacing, (rows - 1 - (n - 1) // cols) * spacing)
        for n in range(1, count + 1)
        if n not in blocked
    ]
    arcs: list[ArcSpec] = []
    for n in range(1, count + 1):
        if n in blocked:
            continue
        r, c = divmod(n - 1, cols)
        for m in ((n + 1) if c + 1 < cols else None, (n + cols) if r + 1 < rows else None):
            if m is None or m in blocked or (n, m) in removed:
                continue
            if (n, m) in one_way:
                a, b = one_way[(n, m)]
                arcs.append(ArcSpec(a, b, spacing, two_way=False))
            else:
                arcs.append(ArcSpec(n, m, spacing, two_way=True))
    return WarehouseMap.from_specs(
        nodes,
        arcs,
        kind="grid",
        rows=rows,
        cols=cols,
        spacing=spacing,
        blocked_nodes=frozenset(n - 1 for n in blocked),
    )


def parse_movingai(text: str, spacing: float = 1.0) -> WarehouseMap:
    """A MovingAI `.map` (header, then H rows of W cells; `.` free, others blocked) as a
    grid: cell (x, y) is node `y·W + x + 1`."""
    lines = [line.rstrip("\r") for line in text.splitlines()]
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) >= 2:
            header[parts[0].lower()] = parts[1]
        i += 1
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InvalidMap("a MovingAI map needs 'height H' and 'width W' before 'map'") from None
    rows = lines[i + 1 : i + 1 + height]
    if len(rows) != height or any(len(row) < width for row in rows):
        raise InvalidMap(f"the MovingAI map body must have {height} rows of {width} cells")
    blocked = [
        y * width + x + 1
        for y, row in enumerate(rows)
        for x in range(width)
        if row[x] not in ".G"
    ]
    return grid_map(height, width, spacing, blocked_nodes=blocked)


def load_movingai(path: str | Path, spacing: float = 1.0) -> WarehouseMap:
    """Read a MovingAI `.map` file as a grid."""
    return parse_movingai(Path(path).read_text(), spacing)
