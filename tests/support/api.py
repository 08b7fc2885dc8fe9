"""What the API tests share: the contract's example map and the check of a problem+json
answer."""

from __future__ import annotations

from typing import Any

HALL_A: dict[str, Any] = {
    "id": "hall-a",
    "grid": {"rows": 8, "cols": 8, "spacing": 1.0, "blocked_nodes": [20],
             "blocked_arcs": [[3, 4]], "one_way_arcs": [[9, 10]]},
    "vehicle": {"speed": 1.0, "acceleration": 2.0, "deceleration": 2.0,
                "rotation_time": 1.0, "clearance": 0.5},
}
PAPER_VEHICLE = HALL_A["vehicle"]


def assert_problem(response: Any, status: int, kind: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body: dict[str, Any] = response.json()
    assert body["type"].endswith("/" + kind), body
    assert body["status"] == status
    assert body["title"] and body["detail"]
    return body
