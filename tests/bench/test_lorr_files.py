"""bench/lorr_files.py: the LoRR start-kit's problem, map, agents and tasks files read in
full, and every file not of its format refused with `name:line: expected ..., found ...`."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

from lorr_files import LorrFormatError, read_map, read_problem  # noqa: E402

REAL = (Path(__file__).resolve().parents[3] / "shared" / "lorr" / "warehouse_small"
        / "warehouse_small_200.json")

# Locations 0..14; blocked: 2 and 10 ('@'); 6 is an emitter 'E', 8 a service point 'S'.
MAP = "type octile\nheight 3\nwidth 5\nmap\n..@..\n.E.S.\n@....\n"
AGENTS = "2\n0\n6\n"
TASKS = "3\n6\n8\n13\n"
SPEC: dict[str, Any] = {
    "mapFile": "maps/small.map",                 # line 2 of problem.json
    "agentFile": "agents/small.agents",          # line 3
    "teamSize": 2,                               # line 4
    "taskFile": "tasks/small.tasks",             # line 5
    "numTasksReveal": 1.5,
    "agentCounter": 10,
    "delayConfig": {"seed": 0, "pDelay": 0.02},
}


def write(tmp: Path, *, map_text: str = MAP, agents: str = AGENTS, tasks: str = TASKS,
          spec: dict[str, Any] | None = None, json_text: str | None = None,
          newline: str = "\n") -> Path:
    """An instance in tmp (files in subfolders, as the league lays them out): its .json."""
    files = {"maps/small.map": map_text, "agents/small.agents": agents,
             "tasks/small.tasks": tasks,
             "problem.json": json.dumps(SPEC if spec is None else spec, indent=4)
             if json_text is None else json_text}
    for name, text in files.items():
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).write_bytes(text.replace("\n", newline).encode())
    return tmp / "problem.json"


def test_reads_a_small_instance(tmp_path: Path) -> None:
    p = read_problem(write(tmp_path))
    assert (p.grid.width, p.grid.height) == (5, 3)
    assert p.grid.rows == ("..@..", ".E.S.", "@....")
    assert [loc for loc in range(15) if not p.grid.is_free(loc)] == [2, 10]
    assert p.starts == [0, 6]
    assert p.tasks == [[6], [8], [13]]
    assert (p.team_size, p.num_tasks_reveal, p.agent_counter) == (2, 1.5, 10)
    assert p.delay_config == {"seed": 0, "pDelay": 0.02}
    assert p.path == (tmp_path / "problem.json").resolve()


def test_load_instance_gives_grid_nodes(tmp_path: Path) -> None:
    import lifelong_sim

    inst = lifelong_sim.load_instance(write(tmp_path, tasks="1\n6, 8\n"))
    assert inst.starts == [1, 7]
    assert inst.tasks == [[7, 9]]
    assert (inst.width, inst.height, inst.team_size, inst.reveal) == (5, 3, 2, 3)
    assert inst.blocked_nodes() == [3, 11]
    assert inst.name == "problem"


def test_optional_keys_default(tmp_path: Path) -> None:
    spec = {k: SPEC[k] for k in ("mapFile", "agentFile", "teamSize", "taskFile")}
    p = read_problem(write(tmp_path, spec={**spec, "delayConfig": None}))
    assert (p.num_tasks_reveal, p.agent_counter, p.delay_config) == (1.0, 10, {})


def test_comment_and_blank_lines_before_the_counts(tmp_path: Path) -> None:
    p = read_problem(write(tmp_path, agents="# version for LoRR 2024\n\n# more\n2\n0\n\n6\n",
                           tasks="# version for LoRR 2024\n  # indented\n2\n6\n\n8\n"))
    assert p.starts == [0, 6]
    assert p.tasks == [[6], [8]]


def test_tasks_of_several_errands(tmp_path: Path) -> None:
    p = read_problem(write(tmp_path, tasks="3\n6,8\n 6 , 8 ,13 \n4\n"))
    assert p.tasks == [[6, 8], [6, 8, 13], [4]]


def test_agents_file_longer_than_the_team(tmp_path: Path) -> None:
    p = read_problem(write(tmp_path, agents="5\n0\n6\n8\n13\n14\n"))
    assert p.starts == [0, 6]
    # A count above the lines there are is fine too while the team is there.
    assert read_problem(write(tmp_path, agents="9\n0\n6\n")).starts == [0, 6]


def test_crlf_line_ends_and_trailing_blank_lines(tmp_path: Path) -> None:
    path = write(tmp_path, map_text=MAP + "\n\n", agents="# c\n" + AGENTS + "\n",
                 tasks="# c\n3\n6,8\n8\n13\n", newline="\r\n")
    p = read_problem(path)
    assert p.grid.rows == ("..@..", ".E.S.", "@....")
    assert p.starts == [0, 6]
    assert p.tasks == [[6, 8], [8], [13]]


def test_map_header_in_any_order_and_case(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_text("Width 5\nHEIGHT 3\n\nTYPE octile\nMap\n"
                                    "..@..\nSE.GT\nOW...\n\n")
    grid = read_map(tmp_path / "m.map")
    assert [grid.is_free(loc) for loc in range(5, 15)] == [True] * 4 + [False] * 3 + [True] * 3


def _mapped(old: str, new: str) -> str:
    assert old in MAP
    return MAP.replace(old, new)


BAD: list[tuple[str, dict[str, Any], str, str]] = [
    # (case, files to write, where, part of the reason)
    ("agent not an integer", {"agents": "2\n0\nabc\n"}, "small.agents:3",
     "expected an agent's start location (an integer row*width+col), found 'abc'"),
    ("errand not an integer", {"tasks": "3\n6\n8,x\n13\n"}, "small.tasks:3",
     "expected errand locations separated by commas, found '8,x'"),
    ("agent outside", {"agents": "# c\n2\n0\n15\n"}, "small.agents:4",
     "location 15 is outside the 5×3 map (0..14)"),
    ("errand outside", {"tasks": "1\n-1\n"}, "small.tasks:2", "location -1 is outside"),
    ("agent on a blocked cell", {"agents": "2\n0\n2\n"}, "small.agents:3",
     "location 2 (row 0, col 2) is a blocked cell '@' of small.map"),
    ("errand on a blocked cell", {"tasks": "2\n6\n6, 10\n"}, "small.tasks:3",
     "location 10 (row 2, col 0) is a blocked cell '@'"),
    ("map row too short", {"map_text": _mapped(".E.S.\n", ".E.S\n")}, "small.map:6",
     "expected a map row of 5 characters (width 5), found 4: '.E.S'"),
    ("map row too long", {"map_text": _mapped("@....\n", "@.....\n")}, "small.map:7",
     "expected a map row of 5 characters (width 5), found 6"),
    ("no map line", {"map_text": _mapped("map\n", "")}, "small.map:4",
     "expected a header line 'type NAME', 'height H', 'width W' or 'map', found '..@..'"),
    ("no map line, no rows", {"map_text": "type octile\nheight 3\nwidth 5\n"}, "small.map:4",
     "expected a 'map' line after the header (type, height, width), found end of file"),
    ("fewer rows than height", {"map_text": _mapped("height 3", "height 4")}, "small.map:8",
     "expected 4 map rows (height 4), found end of file after 3"),
    ("more rows than height", {"map_text": MAP + ".....\n"}, "small.map:8",
     "expected end of file after the 3 map rows (height 3), found '.....'"),
    ("height not an integer", {"map_text": _mapped("height 3", "height three")},
     "small.map:2", "expected the height as a positive integer, found 'three'"),
    ("no width", {"map_text": _mapped("width 5\n", "")}, "small.map:3",
     "expected a 'width N' line before 'map', found none"),
    ("agents count missing", {"agents": "# only a comment\n\n"}, "small.agents:3",
     "expected the count of agents (an integer), found end of file"),
    ("agents count not an integer", {"agents": "two\n0\n6\n"}, "small.agents:1",
     "expected the count of agents (a non-negative integer), found 'two'"),
    ("tasks count not an integer", {"tasks": "# c\n3 tasks\n6\n8\n13\n"}, "small.tasks:2",
     "expected the count of tasks (a non-negative integer), found '3 tasks'"),
    ("tasks file empty", {"tasks": ""}, "small.tasks:1",
     "expected the count of tasks (an integer), found end of file"),
    ("fewer agent lines than teamSize", {"agents": "2\n0\n"}, "small.agents:3",
     "expected 2 agent locations (teamSize), 1 read so far, found end of file"),
    ("agents count below teamSize", {"agents": "1\n0\n6\n"}, "small.agents:1",
     "expected a count of at least teamSize 2, found 1"),
    ("two agents on one cell", {"agents": "2\n6\n6\n"}, "small.agents:3",
     "found location 6 again (line 2)"),
    ("empty errand", {"tasks": "2\n3,,4\n6\n"}, "small.tasks:2",
     "expected errand locations separated by commas, found '3,,4' (an empty errand)"),
    ("trailing comma", {"tasks": "1\n6,\n"}, "small.tasks:2", "(an empty errand)"),
    ("fewer tasks than the count", {"tasks": "4\n6\n8\n13\n"}, "small.tasks:5",
     "expected 4 tasks (the count on line 1), 3 read so far, found end of file"),
    ("missing key", {"spec": {k: v for k, v in SPEC.items() if k != "taskFile"}},
     "problem.json:1", "expected key 'taskFile' (a path string), found keys 'mapFile'"),
    ("teamSize a string", {"spec": {**SPEC, "teamSize": "2"}}, "problem.json:4",
     "expected teamSize to be a positive integer, found \"2\""),
    ("teamSize a boolean", {"spec": {**SPEC, "teamSize": True}}, "problem.json:4",
     "expected teamSize to be a positive integer, found true"),
    ("delayConfig a list", {"spec": {**SPEC, "delayConfig": [1]}}, "problem.json:8",
     "expected delayConfig to be an object"),
    ("missing map file", {"spec": {**SPEC, "mapFile": "maps/nope.map"}}, "problem.json:2",
     "expected mapFile 'maps/nope.map' to be a file, found no file "),
    ("malformed json", {"json_text": '{\n  "mapFile": "maps/small.map",\n  "teamSize": 2,\n}\n'},
     "problem.json:4", "expected JSON, found a syntax error: "),
    ("json not an object", {"json_text": "\n[1, 2]\n"}, "problem.json:1",
     "expected a JSON object, found '[1, 2]'"),
]


@pytest.mark.parametrize(("files", "where", "reason"), [c[1:] for c in BAD],
                         ids=[c[0] for c in BAD])
def test_bad_files_name_the_file_and_line(tmp_path: Path, files: dict[str, Any], where: str,
                                          reason: str) -> None:
    with pytest.raises(LorrFormatError) as caught:
        read_problem(write(tmp_path, **files))
    message = str(caught.value)
    assert message.startswith(where + ": "), message
    assert reason in message, message
    assert isinstance(caught.value, ValueError)
    assert f"{caught.value.path.name}:{caught.value.line}" == where


def test_missing_map_file_names_its_path(tmp_path: Path) -> None:
    with pytest.raises(LorrFormatError) as caught:
        read_problem(write(tmp_path, spec={**SPEC, "mapFile": "maps/nope.map"}))
    assert str(tmp_path / "maps" / "nope.map") in str(caught.value)
    with pytest.raises(LorrFormatError, match=r"^nope\.map: no such file: .*nope\.map$"):
        read_map(tmp_path / "nope.map")
    with pytest.raises(LorrFormatError, match=r"^absent\.json: no such file: "):
        read_problem(tmp_path / "absent.json")


def test_not_utf8(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_bytes(MAP.encode().replace(b"..@..", b"..\xff.."))
    with pytest.raises(LorrFormatError, match=r"^m\.map:5: expected UTF-8 text, found byte 0xff"):
        read_map(tmp_path / "m.map")


@pytest.mark.skipif(not REAL.is_file(), reason=f"{REAL} is absent (../shared/lorr beside the repo)")
def test_the_real_warehouse_small_instance() -> None:
    p = read_problem(REAL)
    lines = (REAL.parent / json.loads(REAL.read_text())["taskFile"]).read_text().splitlines()
    count = int(next(line for line in lines if line.strip() and not line.startswith("#")))
    assert len(p.starts) == 200 == p.team_size
    assert len(p.tasks) == count
    assert (p.grid.width, p.grid.height) == (57, 33)
    assert all(p.grid.is_free(loc) for task in p.tasks for loc in task)
