"""Prometheus metrics of one app (prometheus-client, a registry of its own per app).

    agv_http_requests_total{method, route, status}     requests by route template
    agv_http_request_duration_seconds{method, route}   latency (the event stream excepted)
    agv_problems_total{type}                           problem+json answers by type
    agv_planning_seconds{algorithm, heuristic}         planning time of each route request
    agv_planning_expanded_states{algorithm, heuristic} states each search expanded
    agv_windows{map} · agv_agvs{map} · agv_routes{map} what each map holds, at scrape time
    agv_retimings_total{map}                           routes re-timed by reports and delays
    agv_vda5050_order_rejections_total{map}            orders VDA 5050 vehicles rejected
    agv_role{role}                                     1 for this instance's role (leader,
                                                       follower), 0 for the other
    agv_journal_lag_seconds                            how far a follower's applied journal
                                                       may be behind the database (0: leader)

The request metrics come from an ASGI middleware that reads the matched route's template
(`/v1/maps/{map_id}/routes`, never the raw path: label values stay few) and, for problem
answers, their `type`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator

from prometheus_client import CollectorRegistry, Counter, Histogram
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.logs import CALLER, key_id, log_access
from app.core import Fleet, PlanStats
from app.replica import ReplicaStatus

__all__ = ["Metrics", "MetricsMiddleware"]

_PLANNING_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0,
                     2.5, 5.0)
_EXPANDED_BUCKETS = (10, 30, 100, 300, 1000, 3000, 10_000, 30_000, 100_000, 300_000)
_PROBLEM_PREFIX = "/problems/"


class _FleetCollector(Collector):
    """Per-map gauges read when Prometheus scrapes (no bookkeeping in the hot paths)."""

    def __init__(self, fleets: Callable[[], list[Fleet]]) -> None:
        self.fleets = fleets

    def collect(self) -> Iterator[Metric]:
        windows = GaugeMetricFamily("agv_windows", "Windows held (node and lane).", labels=["map"])
        agvs = GaugeMetricFamily("agv_agvs", "AGVs with a route or standing idle.",
                                 labels=["map"])
        routes = GaugeMetricFamily("agv_routes", "Committed routes.", labels=["map"])
        retimed = CounterMetricFamily("agv_retimings", "Routes re-timed by reports, delays "
                                      "and new windows before them.", labels=["map"])
        rejected = CounterMetricFamily(
            "agv_vda5050_order_rejections", "Order rejections VDA 5050 vehicles reported "
            "(through the bridge's `last_error`).", labels=["map"])
        for fleet in self.fleets():
            rejected.add_metric([fleet.map_id], fleet.order_rejections)
            agv_count, route_count = fleet.counts()
            windows.add_metric([fleet.map_id], fleet.window_count())
            agvs.add_metric([fleet.map_id], agv_count)
            routes.add_metric([fleet.map_id], route_count)
            retimed.add_metric([fleet.map_id], fleet.retimings)
        yield from (windows, agvs, routes, retimed, rejected)


class _RoleCollector(Collector):
    """Leader or follower, and the follower's lag, read when Prometheus scrapes."""

    def __init__(self, status: Callable[[], ReplicaStatus]) -> None:
        self.status = status

    def collect(self) -> Iterator[Metric]:
        status = self.status()
        role = GaugeMetricFamily("agv_role", "This instance's role (1) on its database.",
                                 labels=["role"])
        for name in ("leader", "follower"):
            role.add_metric([name], 1.0 if status.role == name else 0.0)
        yield role
        yield GaugeMetricFamily("agv_journal_lag_seconds", "Seconds since this instance "
                                "last had every committed change applied (0 on the leader).",
                                value=status.lag_s())


class Metrics:
    def __init__(self, fleets: Callable[[], list[Fleet]],
                 status: Callable[[], ReplicaStatus] | None = None) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter("agv_http_requests", "HTTP requests by route and status.",
                                ["method", "route", "status"], registry=self.registry)
        self.latency = Histogram("agv_http_request_duration_seconds", "HTTP request latency.",
                                 ["method", "route"], registry=self.registry)
        self.problems = Counter("agv_problems", "Problem answers (4xx, 5xx) by type.",
                                ["type"], registry=self.registry)
        self.planning = Histogram("agv_planning_seconds", "Planning time per route request.",
                                  ["algorithm", "heuristic"], buckets=_PLANNING_BUCKETS,
                                  registry=self.registry)
        self.expanded = Histogram("agv_planning_expanded_states",
                                  "States expanded per route request.",
                                  ["algorithm", "heuristic"], buckets=_EXPANDED_BUCKETS,
                                  registry=self.registry)
        self.registry.register(_FleetCollector(fleets))
        if status is not None:
            self.registry.register(_RoleCollector(status))

    def planned(self, stats: PlanStats) -> None:
        labels = (stats.algorithm, stats.heuristic)
        self.planning.labels(*labels).observe(stats.planning_ms / 1000.0)
        self.expanded.labels(*labels).observe(stats.expanded)


class MetricsMiddleware:
    """Counts every HTTP request by method, route template and status, times it, counts
    problem answers by their type, and writes its access-log line (logs.py); it also
    names the caller (logs.CALLER) for everything the request logs."""

    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        began = time.perf_counter()
        CALLER.set(key_id(dict(scope.get("headers", [])).get(b"authorization", b"")))
        status = 500
        problem = bytearray()
        is_problem = streaming = False

        async def observe(message: Message) -> None:
            nonlocal status, is_problem, streaming
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = dict(message.get("headers", []))
                kind = headers.get(b"content-type", b"")
                is_problem = kind.startswith(b"application/problem+json")
                streaming = kind.startswith(b"text/event-stream")
            elif message["type"] == "http.response.body" and is_problem:
                problem.extend(message.get("body", b""))
            await send(message)

        try:
            await self.app(scope, receive, observe)
        finally:
            route = scope.get("route")
            template = getattr(route, "path", None) or "(unmatched)"
            method = scope.get("method", "")
            self.metrics.requests.labels(method, template, str(status)).inc()
            if not streaming:  # an event stream lasts as long as its client stays
                self.metrics.latency.labels(method, template).observe(
                    time.perf_counter() - began)
            if is_problem:
                self.metrics.problems.labels(_problem_type(bytes(problem))).inc()
            log_access(method, scope.get("path", ""), template, status,
                       time.perf_counter() - began)


def _problem_type(body: bytes) -> str:
    try:
        kind = str(json.loads(body).get("type", ""))
    except (ValueError, AttributeError):
        return "unknown"
    return kind[len(_PROBLEM_PREFIX):] if kind.startswith(_PROBLEM_PREFIX) else kind
