"""Snapshots as versioned data (app/core/snapshot.py): the document names every field of
the state, encoding and decoding give the same state back, a pickled snapshot (format 3)
comes up as the document the current code writes, renaming or moving a core class breaks
pickle but not a snapshot (old or new), and bytes it cannot read are refused with a
reason. (The replay properties of tests/core/test_journal.py restore every snapshot
through the document too; tests/api/test_snapshots.py loads a file written by the
release before.)"""

from __future__ import annotations

import json
import pickle
import sqlite3
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest

import app.core.closures
import app.core.fleet
import app.core.journal
import app.core.route
import app.core.windows
from app.core import snapshot
from app.core.closures import Closure, LanePart
from app.core.dispatch import Wait
from app.core.fleet import IdleAgv
from app.core.journal import SNAPSHOT_FORMAT, FleetState
from app.core.kinematics import VehicleProfile
from app.core.route import PlanStats, Route, Step
from app.core.vda_link import VdaLink
from app.core.windows import LaneWindow, NodeWindow
from tests.support.make_snapshot_fixture import FIXTURES, NAME

FIXTURE = FIXTURES / f"{NAME}.sqlite"


def pickled() -> dict[str, bytes]:
    """The format-3 snapshots of the fixture file, by map (made by the release before)."""
    with sqlite3.connect(f"file:{FIXTURE}?mode=ro", uri=True) as db:
        rows = db.execute("SELECT map_id, format, state FROM snapshots").fetchall()
    assert {fmt for _, fmt, _ in rows} == {3}
    return {map_id: bytes(blob) for map_id, _, blob in rows}


@pytest.fixture(scope="module")
def states() -> dict[str, FleetState]:
    return {m: snapshot.decode(blob, 3) for m, blob in pickled().items()}


def same(a: FleetState, b: FleetState, but: tuple[str, ...] = ()) -> None:
    for f in fields(FleetState):
        if f.name not in but:
            assert getattr(a, f.name) == getattr(b, f.name), f.name


def test_the_document_is_plain_json_with_its_format(states: dict[str, FleetState]) -> None:
    for state in states.values():
        doc = json.loads(snapshot.encode(state))
        assert doc["format"] == SNAPSHOT_FORMAT == 4
        assert isinstance(doc["windows"][0], dict) and isinstance(doc["routes"], dict)


def test_encoding_and_decoding_gives_the_same_state(states: dict[str, FleetState]) -> None:
    for state in states.values():
        same(snapshot.decode(snapshot.encode(state), SNAPSHOT_FORMAT), state)


def test_a_pickle_comes_up_as_the_document_the_code_writes() -> None:
    """The upgrade of format 3 and the encoder of today agree, field for field."""
    for blob in pickled().values():
        upgraded = snapshot._from_pickle(blob)
        assert json.loads(snapshot.encode(snapshot.decode(blob, 3))) == upgraded
        # And the state is the one pickle itself reads (while the classes still match).
        same(snapshot.decode(blob, 3), pickle.loads(blob), but=("format",))  # 4 and 3


def test_the_document_names_every_field_of_the_state(states: dict[str, FleetState]) -> None:
    """A field a core class gains must be given its place in the document (and a new
    format, with an upgrade), or it would silently be lost on restart: every record of
    the fixture's states has the class's fields as its keys, no more, no fewer."""
    def names(cls: Any) -> set[str]:
        return {f.name for f in fields(cls)}

    seen: set[type] = set()

    def check(cls: type, doc: dict[str, Any]) -> None:
        assert set(doc) == names(cls), cls.__name__
        seen.add(cls)

    for state in states.values():
        doc = snapshot._encode(state)
        check(FleetState, doc)
        for route in state.routes.values():
            r = snapshot._encode_route(route)
            check(Route, r)
            check(PlanStats, r["stats"])
            assert len(r["steps"][0]) == len(fields(Step))
            seen.add(Step)
            for w in [*route.waiting_for, *route.blocked_by]:
                check(Wait, snapshot._encode_wait(w))
            if route.vehicle is not None:
                check(VehicleProfile, snapshot._encode_vehicle(route.vehicle))
        for w in state.windows:
            ((kind, body),) = snapshot._encode_window(w).items()
            check(NodeWindow if kind == "node" else LaneWindow, body)
        for idle in state.idle.values():
            check(IdleAgv, snapshot._encode_idle(idle))
        for closure in state.closures.values():
            c = snapshot._encode_closure(closure)
            check(Closure, c)
            for part in c["lanes"]:
                check(LanePart, part)
        for link in doc["links"].values():
            check(VdaLink, link)
    # The fixture has one of each (else this test proves less than it says).
    assert seen == {FleetState, Route, PlanStats, Step, Wait, VehicleProfile, NodeWindow,
                    LaneWindow, IdleAgv, Closure, LanePart, VdaLink}


def test_a_pickle_of_an_earlier_format_3_release_loads(
        monkeypatch: pytest.MonkeyPatch, states: dict[str, FleetState]) -> None:
    """Format 3 was written for a while with the windows in reservations.py, and routes
    without their later fields (stop_now, order_shapes, released_at): they come up with
    those fields' defaults, as the release before filled them in."""
    live = pickle.loads(pickled()["hall-a"])
    for cls in (NodeWindow, LaneWindow):
        monkeypatch.setattr(cls, "__module__", "app.core.reservations")
    blob = pickle.dumps(live, protocol=pickle.HIGHEST_PROTOCOL)
    assert b"app.core.reservations" in blob and b"app.core.windows" not in blob
    same(snapshot.decode(blob, 3), states["hall-a"])
    # The same pickle with Route's later fields left out of its slots.
    monkeypatch.undo()
    assert any(r.released_at is not None for r in live.routes.values())
    doc = snapshot._from_pickle(_without(blob, b"released_at"))
    assert all(r["released_at"] is None for r in doc["routes"].values())
    assert snapshot._decode(doc).routes.keys() == live.routes.keys()


def _without(blob: bytes, field: bytes) -> bytes:
    """The pickle with every slot named `field` renamed to a name no class has."""
    assert len(field) == len(b"released_at")
    return blob.replace(field, b"zzzzzzzzzzz")


#: Core classes a pickle names, as (module, class name).
RENAMED = [(app.core.fleet, "IdleAgv"), (app.core.route, "Route"),
           (app.core.windows, "NodeWindow"), (app.core.closures, "Closure"),
           (app.core.journal, "FleetState")]


@pytest.mark.parametrize(("module", "name"), RENAMED, ids=[n for _, n in RENAMED])
def test_renaming_a_core_class_breaks_pickle_but_not_a_snapshot(
        monkeypatch: pytest.MonkeyPatch, states: dict[str, FleetState], module: Any,
        name: str) -> None:
    """The class is renamed and moved (`app.core.<module>.<name>` is gone; the class is
    `app.core.renamed.Renamed<name>`), as a refactoring would leave it; the modules that
    use it hold the class itself, as they would after the refactoring."""
    blobs = pickled()
    fresh = {m: snapshot.encode(s) for m, s in states.items()}  # written before too
    cls = getattr(module, name)
    monkeypatch.delattr(module, name)
    qualname, modname = cls.__qualname__, cls.__module__
    cls.__qualname__, cls.__module__ = f"Renamed{name}", "app.core.renamed"
    try:
        naming = [m for m, blob in blobs.items() if name.encode() in blob]
        assert naming  # the class is in the fixture's pickles
        for map_id, blob in blobs.items():
            if map_id in naming:
                with pytest.raises(AttributeError, match=name):
                    pickle.loads(blob)  # what the store did before format 4
            same(snapshot.decode(blob, 3), states[map_id])  # the pickle, read as data
            same(snapshot.decode(fresh[map_id], SNAPSHOT_FORMAT), states[map_id])
            # A state taken after the rename is encoded (and read back) all the same.
            same(snapshot.decode(snapshot.encode(states[map_id]), SNAPSHOT_FORMAT),
                 states[map_id])
        with pytest.raises((AttributeError, pickle.PicklingError)):
            pickle.dumps(states[naming[0]])  # pickle cannot even write it now
    finally:
        cls.__qualname__, cls.__module__ = qualname, modname


def test_a_pickle_that_names_anything_else_is_refused_and_runs_nothing(
        tmp_path: Path) -> None:
    ran = tmp_path / "ran"
    evil = pickle.dumps(_Touch(str(ran)))
    with pytest.raises(snapshot.SnapshotUnreadable,
                       match=r"(posix|os)\.system is not part of a snapshot"):
        snapshot.decode(evil, 3)
    assert not ran.exists()


class _Touch:
    """Unpickled by pickle itself, it would run a shell command."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        import os

        return (os.system, (f"touch {self.path}",))


@pytest.mark.parametrize(("blob", "fmt", "reason"), [
    (b"{not json", 4, "not a JSON snapshot"),
    (b"[1, 2]", 4, "no object at its top"),
    (b'{"format": 4, "spec": {}}', 4, "missing or malformed field"),
    (b'{"format": 4, "spec": {}, "windows": [], "next_window_id": 1, "routes": []}', 4,
     "missing or malformed field .AttributeError"),
    (b'{"format": 5}', 4, "the document says format 5, its row says 4"),
    (b'{"format": 9}', 9, "snapshot format 9 is unknown"),
    (b"\x80\x05garbage", 3, "damaged pickled snapshot"),
    (b"{}", 2, "snapshot format 2 is a pickle of an early release"),
])
def test_bytes_it_cannot_read_are_refused_with_a_reason(blob: bytes, fmt: int,
                                                         reason: str) -> None:
    with pytest.raises(snapshot.SnapshotUnreadable, match=reason):
        snapshot.decode(blob, fmt)


def test_an_upgrade_chain_brings_an_old_document_up(
        monkeypatch: pytest.MonkeyPatch, states: dict[str, FleetState]) -> None:
    """How the next format will come in: a format-5 code reads a format-4 document through
    the upgrade from 4 (here a stand-in that renames a document field)."""
    state = states["line"]
    old = snapshot.encode(state)

    def from_4(doc: dict[str, Any]) -> dict[str, Any]:
        doc = {**doc, "format": 5, "clock": doc["map_time"]}
        del doc["map_time"]
        return doc

    real = snapshot._decode
    monkeypatch.setattr(snapshot, "SNAPSHOT_FORMAT", 5)
    monkeypatch.setattr(snapshot, "_UPGRADES", {4: from_4})
    monkeypatch.setattr(snapshot, "_decode", lambda d: real(
        {**{k: v for k, v in d.items() if k != "clock"}, "map_time": d["clock"]}))
    assert snapshot.decode(old, 4).format == 5
    same(snapshot.decode(old, 4), state, but=("format",))
    same(snapshot.decode(pickled()["line"], 3), state, but=("format",))  # 3 → 4 → 5
