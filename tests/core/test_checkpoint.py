"""A change that fails half-way leaves the fleet exactly as it was (app/core/checkpoint.py).

The random operation sequences of test_properties, on maps whose idle AGVs make way (both
execution modes, so re-timing, release, make-way and closures all run), with one failure
injected into a random operation at a random point: the journal refusing to write (after
the whole change is made), re-timing raising in the middle of a propagation, or the
table's add / remove raising part-way through a commit or a re-timing. After the failure
the fleet's whole state (every window with its place in its order, every route, the idle
AGVs, holds, closures, the clock, the event ids) equals what it was before, no event was
published, and the sequence goes on conflict-free from there.
"""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import CoreError, Fleet, HeuristicCache, MakeWayPolicy
from app.core.execution import ExecutionModel
from tests.core.test_properties import apply, make_way_scenarios
from tests.support.properties import COMMON, PROFILES, MapSpec, table_conflicts

STATS: Counter[str] = Counter()


class Injected(RuntimeError):
    """The failure the test injects."""


def state_of(fl: Fleet) -> dict[str, Any]:
    """Everything a fleet knows, as plain comparable data."""
    windows, next_id = fl.table.export()
    return {
        "windows": sorted((w.id, type(w).__name__, tuple(asdict(w).items())) for w in windows),
        "next_window_id": next_id,
        "routes": {a: asdict(r) for a, r in sorted(fl.routes.items())},
        "idle": {a: asdict(i) for a, i in sorted(fl.idle.items())},
        "closures": {i: asdict(c) for i, c in sorted(fl.closures.items())},
        "next_closure": fl.next_closure,
        "hold_pending": dict(fl.dispatch.hold_pending),
        "closure_pending": dict(fl.dispatch.closure_pending),
        "map_time": fl.map_time,
        "events": fl.events.last_id,
        "vehicles": dict(fl.vehicles),
        "movable": sorted(fl.movable),
        "retimings": fl.retimings,
    }


def arm(target: Callable[..., Any], after: int, fired: list[str], name: str
        ) -> Callable[..., Any]:
    """`target`, raising `Injected` on call number `after` (once; then itself again)."""
    calls = [0]

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == after + 1 and not fired:
            fired.append(name)
            raise Injected(name)
        return target(*args, **kwargs)

    return wrapped


def inject(fl: Fleet, where: str, after: int, fired: list[str]) -> Callable[[], None]:
    """Arm one failure point; returns what disarms it."""
    owner: Any = {"journal": fl.journal, "retime": fl.dispatch, "add": fl.table,
                  "remove": fl.table}[where]
    method = {"journal": "record"}.get(where, where)
    setattr(owner, method, arm(getattr(owner, method), after, fired, where))
    return lambda: owner.__dict__.pop(method, None)


WHERE = st.sampled_from(["journal", "retime", "add", "remove"])


@settings(max_examples=150, **COMMON)  # type: ignore[arg-type]
@given(scenario=make_way_scenarios(), mode=st.sampled_from(["timetable", "confirmed"]),
       data=st.data())
def test_a_change_that_fails_half_way_takes_everything_back(
    scenario: tuple[MapSpec, str, list[tuple[Any, ...]]], mode: str, data: st.DataObject,
) -> None:
    """Each operation is tried first with a failure armed at a drawn point; where it
    fires, the fleet must be as before, and the operation is then made for real."""
    spec, profile, ops = scenario
    note(repr((scenario, mode)))
    vehicle = PROFILES[profile]
    fl = Fleet("test", spec.build(), vehicle, HeuristicCache(),
               execution=ExecutionModel.build(mode, vehicle),
               make_way=MakeWayPolicy("make_way", depth=2))
    published: list[int] = []
    fl.events.subscribe(lambda e: published.append(e.id))
    for i, op in enumerate(ops):
        where = data.draw(WHERE, "where")  # (the journal is written once per change)
        after = 0 if where == "journal" else data.draw(st.integers(0, 8), "after")
        fired: list[str] = []
        disarm = inject(fl, where, after, fired)
        before, seen = state_of(fl), len(published)
        try:
            apply(fl, op)
        except Injected:
            STATS[f"injected into {op[0]} at {where}"] += 1
            assert state_of(fl) == before, f"op {i} {op} failed at {where} half-way"
            assert len(published) == seen, "a failed change published events"
        except CoreError:
            assert state_of(fl) == before, f"op {i} {op} was refused but changed the fleet"
        finally:
            disarm()
        if fired:
            with contextlib.suppress(CoreError):
                apply(fl, op)  # for real this time
        STATS[f"ran {op[0]}"] += 1
        # A route blocked behind a constraint with no end keeps its windows where they
        # were, overlapping it (§7: blocked, not conflicting; issue 23 takes them out).
        assert [c for c in table_conflicts(fl)
                if "direction=0" not in c and "blocked=True" not in c] == [], \
            f"after op {i} {op}"


def teardown_module() -> None:
    print("\ncheckpoint injections:", dict(sorted(STATS.items())))
