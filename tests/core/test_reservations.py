"""The passing order a new window takes in the reservation table (planning model §7)."""

from __future__ import annotations

import math

from app.core.reservations import NodeWindow, ReservationTable


def _window(table: ReservationTable, holder: str, start: float, end: float,
            blocked: bool = False) -> NodeWindow:
    w = NodeWindow(table.next_id(), "route", holder, 0, start, end, blocked=blocked)
    table.add(w)
    return w


def _order(w: NodeWindow) -> float:
    assert w.order is not None
    return w.order


def test_a_new_window_goes_where_its_start_falls() -> None:
    table = ReservationTable(0.0)
    a = _window(table, "a", 0.0, 2.0)
    c = _window(table, "c", 10.0, 12.0)
    b = _window(table, "b", 5.0, 7.0)
    assert _order(a) < _order(b) < _order(c)


def test_a_window_before_a_blocked_one_that_kept_an_earlier_start() -> None:
    """The 5,000-tick league run's cycle: at one node, `early` is ordered before
    `blocked`, but `blocked` kept the start it had when its route was blocked, earlier
    than `early`'s (its end is unknown). A route planned to pass before both must be
    ordered before both, not between their neighbours by start (it then waited for
    `early`, which it was planned to pass first)."""
    table = ReservationTable(0.0)
    early = _window(table, "early", 114.2, 116.2)
    blocked = _window(table, "blocked", 117.2, math.inf, blocked=True)
    table.update(early.id, start=117.3, end=120.3)  # re-timed later: the order stays
    assert _order(early) < _order(blocked)
    new = _window(table, "new", 114.5, 116.5)
    assert _order(new) < _order(early) < _order(blocked)


def test_many_windows_at_one_start_keep_the_order_they_came_in() -> None:
    table = ReservationTable(0.0)
    windows = [_window(table, f"h{i}", 1.0, 1.0) for i in range(60)]
    orders = [_order(w) for w in windows]
    assert orders == sorted(orders) and len(set(orders)) == len(orders)
