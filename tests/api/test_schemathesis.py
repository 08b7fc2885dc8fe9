"""schemathesis against the app's own OpenAPI document (in process, over ASGI): a bounded
number of generated requests per operation, valid and invalid; no 500, and every response
matches the document (status code, content type, headers, schema).

The app runs with an API key (so the 401/403 the document promises are real) and small
limits (so generated maps stay small and searches short)."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from tests.support.apps import make_app

KEY = "schemathesis-key"

app = make_app(api_keys=KEY, max_nodes=400, max_maps=40, max_agvs=200,
               planning_max_expansions=2000, planning_max_seconds=1.0)
# The events stream never ends by itself: it has its own tests (tests/api/test_events.py).
schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(
    operation_id="stream_events")


@schema.parametrize()
@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                 HealthCheck.data_too_large])
def test_api_matches_its_document(case: schemathesis.Case) -> None:
    # Not `positive_data_acceptance`: a schema-valid request may still be a 422 by
    # the contract (an unknown node, a map over the size limit, an inconsistent map).
    case.call_and_validate(headers={"Authorization": f"Bearer {KEY}"},
                           excluded_checks=[positive_data_acceptance])
