"""The League of Robot Runners (LoRR) start-kit's file formats, read in full; a file not of
its format raises `LorrFormatError`: `name:line: expected ..., found ...`.

- **Problem** (`.json`): an object; required `mapFile`, `agentFile`, `taskFile` (path
  strings, relative ones against the json's folder) and `teamSize` (a positive integer);
  optional (absent or `null`: the default) `numTasksReveal` (a positive number, 1),
  `agentCounter` (a positive integer, 10), `delayConfig` (an object, `{}`). Other keys
  (`version`, `agentSize`, ...) are kept in `LorrProblem.spec` unchecked.
- **Map** (MovingAI style): header lines `type NAME` (optional), `height H`, `width W` in any
  order and case, then `map`, then H rows of exactly W characters (trailing spaces dropped),
  then only blank lines. Free cells: `.`, `E` (emitter), `S` (service point) and `G`; any
  other character (`@`, `T`, `O`, `W`, ...) is an obstacle.
- **Agents**: lines beginning with `#` and blank lines may come first; then the count line,
  then one start location a line. The first `teamSize` are the team: a longer file (or a
  count above `teamSize`) is fine, the rest is not read; fewer is an error, and so are two
  robots on one start.
- **Tasks**: `#` lines and blank lines may come first; then the count line, then one task a
  line: its errand locations in order, separated by commas (spaces allowed): `627,871` is a
  task of two errands. Exactly `count` tasks are read, lines after them are not.

A location is `row * width + col` (row 0 at the top), and must be a free cell. Line ends may
be `\\n`, `\\r\\n` or `\\r`; blank lines between entries are skipped. Locations here are LoRR's
(0-based); `bench/lifelong_sim.py` makes them grid nodes (+ 1).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Map characters that are free cells; any other character is an obstacle.
FREE_CELLS = frozenset(".ESG")

_INT = re.compile(r"[+-]?[0-9]{1,18}")
_COUNT = re.compile(r"\+?[0-9]{1,18}")


class LorrFormatError(ValueError):
    """A LoRR file that is not of its format (or absent): `path`, `line` (1-based, or None
    when the error is about the whole file) and `reason`; str() is `name:line: reason`."""

    def __init__(self, path: str | Path, line: int | None, reason: str) -> None:
        self.path, self.line, self.reason = Path(path), line, reason
        where = self.path.name if line is None else f"{self.path.name}:{line}"
        super().__init__(f"{where}: {reason}")


def _show(text: str, quote: bool = True, limit: int = 60) -> str:
    text = text if len(text) <= limit else text[: limit - 3] + "..."
    return repr(text) if quote else text


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as e:              # absent, a directory, no permission, ...
        why = "no such file" if isinstance(e, FileNotFoundError) else f"cannot read ({e.strerror})"
        raise LorrFormatError(path, None, f"{why}: {path}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise LorrFormatError(path, data[: e.start].count(b"\n") + 1, "expected UTF-8 text, "
                              f"found byte 0x{data[e.start]:02x}") from None


class _Lines:
    """A text file's lines (any line end) with a cursor; `fail` raises at a line."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.lines = re.split(r"\r\n|\r|\n", _read_text(path))
        if self.lines[-1] == "":
            self.lines.pop()          # after the final line end
        self.i = 0                    # lines read; the last one read is line self.i

    def fail(self, reason: str, line: int | None = None) -> LorrFormatError:
        return LorrFormatError(self.path, self.i if line is None else line, reason)

    def entry(self, expected: str, comments: bool = False) -> str:
        """The next non-blank line, stripped (skipping `#` lines too if `comments`)."""
        while self.i < len(self.lines):
            text = self.lines[self.i].strip()
            self.i += 1
            if text and not (comments and text.startswith("#")):
                return text
        raise self.fail(f"expected {expected}, found end of file", self.i + 1)


@dataclass(frozen=True)
class LorrMap:
    """A LoRR map: `rows[r][c]` is the cell of location `r * width + c`."""

    path: Path
    width: int
    height: int
    rows: tuple[str, ...]

    def cell(self, loc: int) -> str:
        r, c = divmod(loc, self.width)
        return self.rows[r][c]

    def is_free(self, loc: int) -> bool:
        return 0 <= loc < self.width * self.height and self.cell(loc) in FREE_CELLS


def read_map(path: str | Path) -> LorrMap:
    """Read a MovingAI-style map (the format is in the module's docstring)."""
    f = _Lines(Path(path))
    size: dict[str, int] = {}         # height, width (and type: 0)
    while True:
        parts = f.entry("a 'map' line after the header (type, height, width)").split()
        key = parts[0].lower()
        if key == "map" and len(parts) == 1:
            break
        if key not in ("type", "height", "width") or len(parts) != 2:
            raise f.fail("expected a header line 'type NAME', 'height H', 'width W' or 'map', "
                         f"found {_show(' '.join(parts))}")
        if key in size:
            raise f.fail(f"expected one '{key}' line, found a second one")
        size[key] = 0 if key == "type" else int(parts[1]) if _COUNT.fullmatch(parts[1]) else 0
        if key != "type" and size[key] < 1:
            raise f.fail(f"expected the {key} as a positive integer, found {_show(parts[1])}")
    for key in ("height", "width"):
        if key not in size:
            raise f.fail(f"expected a '{key} N' line before 'map', found none")
    height, width = size["height"], size["width"]
    rows: list[str] = []
    while len(rows) < height:
        if f.i == len(f.lines):
            raise f.fail(f"expected {height} map rows (height {height}), found end of file "
                         f"after {len(rows)}", f.i + 1)
        row = f.lines[f.i].rstrip()
        f.i += 1
        if len(row) != width:
            raise f.fail(f"expected a map row of {width} characters (width {width}), "
                         f"found {len(row)}: {_show(row)}")
        rows.append(row)
    for j in range(f.i, len(f.lines)):
        if f.lines[j].strip():
            raise f.fail(f"expected end of file after the {height} map rows (height "
                         f"{height}), found {_show(f.lines[j].strip())}", j + 1)
    return LorrMap(path=f.path, width=width, height=height, rows=tuple(rows))


def _count(f: _Lines, what: str) -> int:
    """The count line, after `#` comment lines and blank lines."""
    text = f.entry(f"the count of {what} (an integer)", comments=True)
    if not _COUNT.fullmatch(text):
        raise f.fail(f"expected the count of {what} (a non-negative integer), "
                     f"found {_show(text)}")
    return int(text)


def _location(f: _Lines, grid: LorrMap, text: str, what: str) -> int:
    if not _INT.fullmatch(text):
        raise f.fail(f"expected {what} (an integer row*width+col), found {_show(text)}")
    loc, w, h = int(text), grid.width, grid.height
    if not 0 <= loc < w * h:
        raise f.fail(f"location {loc} is outside the {w}×{h} map (0..{w * h - 1})")
    if not grid.is_free(loc):
        r, c = divmod(loc, w)
        raise f.fail(f"location {loc} (row {r}, col {c}) is a blocked cell "
                     f"{grid.cell(loc)!r} of {grid.path.name}")
    return loc


def read_agents(path: str | Path, grid: LorrMap, team_size: int) -> list[int]:
    """The team's start locations: the first `team_size` of the agents file."""
    f = _Lines(Path(path))
    count = _count(f, "agents")
    if count < team_size:
        raise f.fail(f"expected a count of at least teamSize {team_size}, found {count}")
    starts: list[int] = []
    line_of: dict[int, int] = {}      # start location -> its line
    while len(starts) < team_size:
        text = f.entry(f"{team_size} agent locations (teamSize), {len(starts)} read so far")
        loc = _location(f, grid, text, "an agent's start location")
        if loc in line_of:
            raise f.fail(f"expected a start of one agent only, found location {loc} again "
                         f"(line {line_of[loc]})")
        line_of[loc] = f.i
        starts.append(loc)
    return starts


def read_tasks(path: str | Path, grid: LorrMap) -> list[list[int]]:
    """The tasks, each its errand locations in order."""
    f = _Lines(Path(path))
    count = _count(f, "tasks")
    count_line = f.i
    tasks: list[list[int]] = []
    while len(tasks) < count:
        text = f.entry(f"{count} tasks (the count on line {count_line}), "
                       f"{len(tasks)} read so far")
        items = [item.strip() for item in text.split(",")]
        if not all(_INT.fullmatch(item) for item in items):
            empty = " (an empty errand)" if "" in items else ""
            raise f.fail(f"expected errand locations separated by commas, "
                         f"found {_show(text)}{empty}")
        tasks.append([_location(f, grid, item, "an errand location") for item in items])
    return tasks


@dataclass(frozen=True)
class LorrProblem:
    """A LoRR problem with its files read; locations are LoRR's (0-based)."""

    path: Path                        # the .json, resolved
    grid: LorrMap
    starts: list[int]                 # one per robot of the team
    tasks: list[list[int]]            # errand locations per task, in order
    team_size: int
    num_tasks_reveal: float
    agent_counter: int
    delay_config: dict[str, Any]
    spec: dict[str, Any] = field(default_factory=dict)   # the whole json object


_PATH, _POS_INT, _POS_NUM, _OBJECT = ("a path string", "a positive integer",
                                      "a positive number", "an object")
#: key -> (required, what its value must be)
_KEYS = {"mapFile": (True, _PATH), "agentFile": (True, _PATH), "taskFile": (True, _PATH),
         "teamSize": (True, _POS_INT), "numTasksReveal": (False, _POS_NUM),
         "agentCounter": (False, _POS_INT), "delayConfig": (False, _OBJECT)}


def _fits(value: object, what: str) -> bool:
    if what == _PATH:
        return isinstance(value, str) and value.strip() != ""
    if what == _OBJECT:
        return isinstance(value, dict)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return value > 0 and (isinstance(value, int) if what == _POS_INT else value < math.inf)


def read_problem(path: str | Path) -> LorrProblem:
    """Read a LoRR problem `.json` and the map, agents and tasks files it names."""
    path = Path(path).resolve()
    text = _read_text(path)
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as e:
        raise LorrFormatError(path, e.lineno, f"expected JSON, found a syntax error: {e.msg} "
                                              f"(column {e.colno})") from None
    top = text[: text.find("{")].count("\n") + 1 if "{" in text else 1
    if not isinstance(spec, dict):
        raise LorrFormatError(path, top, f"expected a JSON object, found {_show(text.strip())}")

    def line_of(key: str) -> int:
        m = re.search(rf'"{re.escape(key)}"\s*:', text)
        return text[: m.start()].count("\n") + 1 if m else top

    for key, (required, what) in _KEYS.items():
        if required and key not in spec:
            found = ", ".join(map(repr, spec)) or "none"
            raise LorrFormatError(path, top, f"expected key {key!r} ({what}), found keys {found}")
        if (required or spec.get(key) is not None) and not _fits(spec[key], what):
            found = _show(json.dumps(spec[key]), quote=False)
            raise LorrFormatError(path, line_of(key), f"expected {key} to be {what}, found {found}")
    files: dict[str, Path] = {}
    for key in ("mapFile", "agentFile", "taskFile"):
        files[key] = path.parent / spec[key]
        if not files[key].is_file():
            raise LorrFormatError(path, line_of(key), f"expected {key} {spec[key]!r} to be a "
                                                      f"file, found no file {files[key]}")
    grid = read_map(files["mapFile"])
    team = spec["teamSize"]
    return LorrProblem(path=path, grid=grid, starts=read_agents(files["agentFile"], grid, team),
                       tasks=read_tasks(files["taskFile"], grid), team_size=team,
                       num_tasks_reveal=float(spec.get("numTasksReveal") or 1),
                       agent_counter=int(spec.get("agentCounter") or 10),
                       delay_config=dict(spec.get("delayConfig") or {}), spec=spec)
