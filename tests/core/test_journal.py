"""Durability in the core (app/core/journal.py): replaying a map's recorded operations on a
fresh fleet, or on a snapshot taken part way, rebuilds exactly the state the live fleet
has — windows with their ids and passing order, routes with their re-timed steps and
releases, idle AGVs, holds pending or active, the clock, the event log with its ids — on
random operation sequences and on eager executions with delays, breakdowns, holds and next
routes, in both execution modes. And nothing is recorded for what fails or changes
nothing."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from app.core import CoreError, Fleet, HeuristicCache, PlanningBudget, replay, snapshot
from app.core.journal import SNAPSHOT_FORMAT, FleetState
from tests.core.test_execution import EXAMPLES, cases, eager_run
from tests.core.test_properties import apply, scenarios
from tests.support.core_helpers import fleet
from tests.support.properties import COMMON, PROFILES, MapSpec


@dataclass
class ListJournal:
    ops: list[tuple[str, str, dict[str, Any]]] = field(default_factory=list)

    def record(self, map_id: str, op: str, args: dict[str, Any]) -> None:
        # Through JSON, as the store keeps them: what is replayed is a copy.
        self.ops.append((map_id, op, json.loads(json.dumps(args))))


def stored(state: FleetState) -> FleetState:
    """A snapshot as the store keeps it: encoded as its versioned document (snapshot.py)
    and read back, so every replay from a snapshot here is a round trip through it."""
    return snapshot.decode(snapshot.encode(state), SNAPSHOT_FORMAT)


def replayed(live: Fleet, ops: list[tuple[str, str, dict[str, Any]]],
             start: FleetState | None = None) -> Fleet:
    if start is None:
        fresh = Fleet(live.map_id, live.map, live.profile, HeuristicCache(),
                      execution=live.execution)
    else:
        fresh = replay.restore(stored(start), HeuristicCache(), PlanningBudget(),
                               live.max_agvs, live.clock)
    for _, op, args in ops:
        replay.apply(fresh, op, args)
    return fresh


def assert_same(live: Fleet, other: Fleet) -> None:
    a, b = replay.capture(live), replay.capture(other)
    for name in FleetState.__slots__:  # type: ignore[attr-defined]
        assert getattr(a, name) == getattr(b, name), name


@settings(max_examples=150, **COMMON)  # type: ignore[arg-type]
@given(scenario=scenarios())
def test_replaying_operation_sequences_rebuilds_the_state(
    scenario: tuple[MapSpec, str, list[tuple[Any, ...]]],
) -> None:
    spec, profile, ops = scenario
    journal = ListJournal()
    fl = Fleet("test", spec.build(), PROFILES[profile], HeuristicCache(), journal=journal)
    snapshots: list[tuple[int, FleetState]] = [(0, replay.capture(fl))]
    for op in ops:
        count = len(journal.ops)
        try:
            apply(fl, op)
        except CoreError:
            assert len(journal.ops) == count, f"{op} failed but was recorded"
        snapshots.append((len(journal.ops), replay.capture(fl)))
    note(repr(journal.ops))
    assert_same(fl, replayed(fl, journal.ops))
    # From a snapshot part way, with the operations after it.
    at, state = snapshots[len(snapshots) // 2]
    assert_same(fl, replayed(fl, journal.ops[at:], state))


@settings(EXAMPLES, max_examples=150)
@given(case=cases(longest=6.0, holds=True, lifelong=True),
       mode=st.sampled_from(["confirmed", "timetable"]))
def test_replaying_an_eager_execution_rebuilds_the_state(case: Any, mode: str) -> None:
    journal = ListJournal()
    fl, _ = eager_run(case, mode, journal=journal)
    assert_same(fl, replayed(fl, journal.ops))
    assert_same(fl, replayed(fl, [], replay.capture(fl)))  # its snapshot, stored


def test_what_fails_or_changes_nothing_is_not_recorded() -> None:
    journal = ListJournal()
    fl = fleet()
    fl.journal = journal
    fl.plan("A", 1, 8, 0.0, dry_run=True)
    with pytest.raises(CoreError):
        fl.plan("B", 1, 1000, 0.0)
    route = fl.plan("A", 1, 8, 0.0)
    fl.report("A", 1)  # its start again: a repeat
    fl.order_update("A", None)
    fl.order_update("A", None)  # update 0 asked again: the same one
    assert [op for _, op, _ in journal.ops] == ["route.commit", "order.sent"]
    assert journal.ops[0][2]["route"]["steps"][-1][1] == route.arrival_time


def test_replaying_order_updates_and_a_replan_rebuilds_the_state() -> None:
    from app.core import VehicleProfile, grid_map
    from app.core.execution import ExecutionModel

    profile = VehicleProfile(speed=1.0, acceleration=None, deceleration=None,
                             rotation_time=0.0, clearance=0.5)
    journal = ListJournal()
    fl = Fleet("vda", grid_map(4, 4), profile, HeuristicCache(),
               execution=ExecutionModel.build("confirmed", profile, release_horizon=1),
               journal=journal)
    fl.plan("A", 1, 4, 0.0)
    fl.order_update("A", None)
    fl.report("A", 2, time=1.0)
    assert fl.order_update("A", 0) is not None  # update 1: released further
    released = fl.routes["A"].released_until
    fl.plan("A", fl.map.node_ids[fl.routes["A"].steps[released].node], 16, replan=True)
    fl.delay("A", None, 5.0)
    ops = [op for _, op, _ in journal.ops]
    assert ops == ["route.commit", "order.sent", "report", "order.sent", "route.replan",
                   "delay"]
    assert_same(fl, replayed(fl, journal.ops))
    assert_same(fl, replayed(fl, [], replay.capture(fl)))  # its snapshot, stored


@pytest.mark.parametrize("mode", ["timetable", "confirmed"])
def test_a_batch_is_one_operation_and_replays_as_answered(mode: str) -> None:
    from app.core import UNSET, grid_map
    from app.core.batch import BatchFailed, BatchItem
    from app.core.execution import ExecutionModel
    from tests.support.core_helpers import PAPER_PROFILE

    journal = ListJournal()
    fl = Fleet("b", grid_map(4, 4), PAPER_PROFILE, HeuristicCache(),
               execution=ExecutionModel.build(mode, PAPER_PROFILE), journal=journal)
    fl.set_idle("X", 6)
    fl.plan("H", 16, 13, 0.0)
    items = [BatchItem("A", 1, 4, 0.0, UNSET), BatchItem("B", 5, 8, 0.0, UNSET),
             BatchItem("X", 6, 11, 1.0, UNSET)]
    fl.plan_batch(items, dry_run=True)
    with pytest.raises(BatchFailed):  # 13 is H's goal for good
        fl.plan_batch([BatchItem("C", 9, 13, 0.0, UNSET)])
    at = len(journal.ops)
    _, plan = fl.plan_batch(items)
    fl.report("A", 2, time=1.5)
    ops = [op for _, op, _ in journal.ops]
    assert ops == ["idle", "route.commit", "batch.commit", "report"]
    # The routes as answered, in the order they were planned (and are replayed).
    assert [r["agv"] for r in journal.ops[at][2]["routes"]] == [
        p.route.agv_id for p in plan.planned]
    assert_same(fl, replayed(fl, journal.ops))
