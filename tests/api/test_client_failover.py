"""The typed client's policy for several instances (app/client_failover.py), on its own:
which URL comes next, what is tried again and with which key. The real thing — a leader
killed under the client — is tests/e2e/test_failover.py."""

from __future__ import annotations

import httpx
import pytest

from app.client_failover import Attempts, Targets, split_urls


def answer(status: int, **headers: str) -> httpx.Response:
    return httpx.Response(status, headers=headers, json={"type": "/problems/no-leader"})


def test_base_urls_from_a_list_or_a_comma_separated_string() -> None:
    assert split_urls("http://a:1/, http://b:2") == ["http://a:1", "http://b:2"]
    assert split_urls(["http://a:1"]) == ["http://a:1"]
    with pytest.raises(ValueError):
        split_urls(" , ")


def test_a_307_is_followed_and_its_instance_kept() -> None:
    targets = Targets(["http://a:1", "http://b:2"])
    tries = Attempts(targets, "POST", "/v1/maps", retry_for=10)
    assert tries.url() == "http://a:1/v1/maps" and tries.with_params()
    assert tries.answered(answer(307, location="http://b:2/v1/maps?x=1")) == 0.0
    assert tries.url() == "http://b:2/v1/maps?x=1" and not tries.with_params()
    assert tries.answered(answer(201)) is None
    assert targets.base() == "http://b:2"  # the next call goes to the leader first


def test_lost_connections_and_503_try_the_next_instance_with_the_same_key() -> None:
    targets = Targets(["http://a:1", "http://b:2"])
    tries = Attempts(targets, "DELETE", "/v1/maps/m", retry_for=10)
    key = tries.headers()["Idempotency-Key"]
    assert tries.lost() is not None and tries.url() == "http://b:2/v1/maps/m"
    pause = tries.answered(answer(503, **{"retry-after": "5"}))
    assert pause is not None and pause <= 1.0  # a takeover takes seconds: no 5 s naps
    assert tries.url() == "http://a:1/v1/maps/m"
    assert tries.headers()["Idempotency-Key"] == key
    assert "Idempotency-Key" not in Attempts(targets, "GET", "/", 10).headers()


def test_no_retry_past_the_time_given_nor_of_an_exhausted_budget() -> None:
    tries = Attempts(Targets(["http://a:1"]), "POST", "/v1/x", retry_for=0)
    assert tries.lost() is None and tries.answered(answer(503)) is None
    budget = httpx.Response(503, json={"type": "/problems/planning-budget-exceeded"})
    assert Attempts(Targets(["http://a:1"]), "POST", "/", 10).answered(budget) is None
