"""Sets of allowed departure times as sorted lists of disjoint closed intervals.

A straight run leaves its node at some time t; each node it passes and each lane it uses
allows some t and forbids others. Intersecting these sets once per arc gives every
departure that clears the whole run, with no trial-and-error over candidate times.
"""

from __future__ import annotations

from bisect import bisect_left

from app.core.conflicts import TIME_EPS

__all__ = ["Span", "intersect", "shifted", "subtract_covered", "subtract_open", "union"]

Span = tuple[float, float]


def shifted(los: list[float], his: list[float], offset: float, lo: float, hi: float
            ) -> list[Span]:
    """The intervals [los[i] − offset, his[i] − offset] that meet [lo, hi]."""
    out: list[Span] = []
    for i in range(bisect_left(his, lo + offset - TIME_EPS), len(los)):
        a = los[i] - offset
        if a > hi + TIME_EPS:
            break
        out.append((a, his[i] - offset))
    return out


def intersect(a: list[Span], b: list[Span]) -> list[Span]:
    # The planner's innermost loop: conditional expressions instead of min/max calls.
    out: list[Span] = []
    i = j = 0
    na, nb = len(a), len(b)
    while i < na and j < nb:
        a_lo, a_hi = a[i]
        b_lo, b_hi = b[j]
        lo = a_lo if a_lo > b_lo else b_lo
        hi = a_hi if a_hi < b_hi else b_hi
        if hi >= lo - TIME_EPS:
            out.append((lo, hi if hi > lo else lo))
        if a_hi < b_hi:
            i += 1
        else:
            j += 1
    return out


def subtract_open(a: list[Span], forbidden: list[Span]) -> list[Span]:
    """a minus the union of open intervals (endpoints stay allowed: touching is fine)."""
    if not forbidden:
        return a
    forbidden = sorted(forbidden)
    out: list[Span] = []
    for lo, hi in a:
        cur = lo
        for f_lo, f_hi in forbidden:
            if f_hi <= cur or f_lo >= hi:
                continue
            if f_lo >= cur:  # (a single instant when they touch: touching is fine)
                out.append((cur, f_lo))
            cur = max(cur, f_hi)
            if cur > hi:
                break
        if cur <= hi:
            out.append((cur, hi))
    return out


def union(a: list[Span], b: list[Span]) -> list[Span]:
    """The union of two sets, merged into disjoint intervals."""
    if not a:
        return b
    if not b:
        return a
    out: list[Span] = []
    for lo, hi in sorted(a + b):
        if out and lo <= out[-1][1] + TIME_EPS:
            if hi > out[-1][1]:
                out[-1] = (out[-1][0], hi)
        else:
            out.append((lo, hi))
    return out


def subtract_covered(a: list[Span], covered: list[Span], eps: float) -> list[Span]:
    """The part of `a` outside the set `covered` (both sorted and disjoint). The pieces
    left keep the endpoints they share with `covered`; a piece cut down to `eps` or less is
    dropped: it is covered up to the tolerance."""
    if not covered:
        return a
    out: list[Span] = []
    j = 0
    for lo, hi in a:
        while j < len(covered) and covered[j][1] + eps < lo:
            j += 1
        cur, cut = lo, False
        k = j
        while k < len(covered) and covered[k][0] - eps <= hi:
            c_lo, c_hi = covered[k]
            if c_lo - cur > eps:
                out.append((cur, c_lo))
            cur, cut = max(cur, c_hi), True
            if cur >= hi:
                break
            k += 1
        if cur <= hi and (not cut or hi - cur > eps):
            out.append((cur, hi))
    return a if out == a else out  # the same list when nothing was cut
