"""Types shared by the schemas: node ids, headings, times, identifiers."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, Strict, StrictInt, StringConstraints

__all__ = [
    "MAX_ABS_TIME",
    "AgvId",
    "Heading",
    "MapId",
    "NodeId",
    "Time",
    "absent",
]

#: Times beyond this many seconds are refused: doubles lose the 1e-6 s tolerance there.
MAX_ABS_TIME = 1e12

NodeId = Annotated[
    StrictInt | Annotated[str, StringConstraints(min_length=1, max_length=128)],
    Field(description="A node id: an integer or a string. A grid's nodes are 1 … rows·cols."),
]

AgvId = Annotated[
    str,
    StringConstraints(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9][A-Za-z0-9._:@-]*$"),
    Field(description="Vehicle (or holder) id: letters, digits and `._:@-`, up to 128.",
          examples=["AGV2"]),
]

MapId = Annotated[
    str,
    StringConstraints(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$"),
    Field(description="Map id: letters, digits and `._-`, up to 64.", examples=["paper-8x8"]),
]

Time = Annotated[
    float,
    Strict(),  # a JSON number (an integer too), never `true`/`false` or a numeric string
    Field(ge=-MAX_ABS_TIME, le=MAX_ABS_TIME, allow_inf_nan=False,
          description="Seconds on the map's clock (the client's; Unix seconds by default)."),
]

Heading = Annotated[
    Literal["N", "E", "S", "W"]
    | Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)],
    Field(description="`N`/`E`/`S`/`W` on a grid (N towards row 0), or degrees "
          "counter-clockwise from +x (east) on any map."),
]


def absent(value: object) -> bool:
    """`Field(exclude_if=absent)`: a field that is left out of the body when it is None
    (the schema keeps it, unlike a model serializer)."""
    return value is None
