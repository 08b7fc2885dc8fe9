"""The OpenAPI document as a product: committed (openapi/openapi.json, by `agv-planner
export-openapi`) and in step with the app; every operation documented; every error
response problem+json; examples on the request schemas."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import fastapi
import pydantic
import pytest

from app.cli import main, openapi_text
from tests.support.apps import ROOT, make_app

COMMITTED = ROOT / "openapi" / "openapi.json"
PINNED = {"fastapi": "0.163.2", "pydantic": "2.14.3"}
METHODS = {"get", "put", "post", "delete", "patch"}


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    result: dict[str, Any] = json.loads(openapi_text(make_app()))
    return result


def operations(doc: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    return [(path, method, op) for path, item in doc["paths"].items()
            for method, op in item.items() if method in METHODS]


def test_the_versions_that_shape_the_document_are_pinned() -> None:
    assert fastapi.__version__ == PINNED["fastapi"]
    assert PINNED["pydantic"] == pydantic.VERSION
    pyproject = (ROOT / "pyproject.toml").read_text()
    for name, version in PINNED.items():
        assert f'"{name}=={version}"' in pyproject


def test_committed_document_is_up_to_date() -> None:
    assert COMMITTED.read_text(encoding="utf-8") == openapi_text(), (
        "openapi/openapi.json drifted from the app: run `agv-planner export-openapi`")


def test_the_document_does_not_depend_on_settings() -> None:
    assert openapi_text(make_app(api_keys="k", demo_map=False, max_nodes=10)) == \
        openapi_text(make_app())


def test_export_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o.json"
    assert main(["export-openapi", "--output", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == COMMITTED.read_text(encoding="utf-8")
    assert main(["export-openapi", "--output", str(out), "--check"]) == 0
    out.write_text("{}\n")
    assert main(["export-openapi", "--output", str(out), "--check"]) == 1
    capsys.readouterr()
    assert main(["export-openapi", "--output", "-"]) == 0
    assert capsys.readouterr().out == COMMITTED.read_text(encoding="utf-8")


def test_console_script_installed() -> None:
    script = Path(sys.executable).parent / "agv-planner"
    result = subprocess.run([str(script), "export-openapi", "-o", "-"], capture_output=True,
                            text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout == COMMITTED.read_text(encoding="utf-8")


def test_every_operation_is_documented(doc: dict[str, Any]) -> None:
    ids = []
    tags = {t["name"] for t in doc["tags"]}
    for path, method, op in operations(doc):
        where = f"{method.upper()} {path}"
        assert op.get("summary"), where
        assert len(op.get("description", "")) > 30, where
        assert op.get("tags") and set(op["tags"]) <= tags, where
        ids.append(op["operationId"])
        assert op["operationId"].isidentifier() and op["operationId"].islower(), where
        for code, response in op["responses"].items():
            assert response.get("description"), (where, code)
    assert len(ids) == len(set(ids))
    assert set(ids) == {
        "create_map", "list_maps", "get_map", "delete_map", "plan_route", "plan_route_batch",
        "list_routes",
        "get_route", "get_route_order", "release_route", "list_reservations", "create_hold",
        "get_reservation",
        "delete_hold", "list_agvs", "get_agv", "set_agv_idle", "update_agv", "remove_agv",
        "report_progress", "report_delay", "get_clock", "advance_clock", "stream_events",
        "healthz", "readyz", "get_problem_type", "get_metrics",
        "create_closure", "list_closures", "get_closure", "delete_closure",
        "web_page"}


def test_contract_paths_and_status_codes(doc: dict[str, Any]) -> None:
    def codes(path: str, method: str) -> set[str]:
        return set(doc["paths"][path][method]["responses"])

    m = "/v1/maps/{map_id}"
    assert {"201", "409", "422", "413", "401", "403"} <= codes("/v1/maps", "post")
    assert {"200"} <= codes("/v1/maps", "get")
    assert {"200", "404"} <= codes(m, "get")
    assert {"204", "404"} <= codes(m, "delete")
    assert {"201", "200", "404", "409", "422", "503", "413"} <= codes(f"{m}/routes", "post")
    assert {"200"} <= codes(f"{m}/routes", "get")
    assert {"200", "404"} <= codes(f"{m}/routes/{{agv_id}}", "get")
    assert {"204", "404"} <= codes(f"{m}/routes/{{agv_id}}", "delete")
    assert {"200", "422"} <= codes(f"{m}/reservations", "get")
    assert {"201", "409"} <= codes(f"{m}/reservations", "post")
    assert {"204", "404", "409"} <= codes(f"{m}/reservations/{{reservation_id}}", "delete")
    assert {"201", "409", "422"} <= codes(f"{m}/closures", "post")
    assert {"200", "404"} <= codes(f"{m}/closures/{{closure_id}}", "get")
    assert {"204", "404"} <= codes(f"{m}/closures/{{closure_id}}", "delete")
    assert {"200", "404", "422"} <= codes(f"{m}/agvs/{{agv_id}}/progress", "post")
    assert {"200", "409"} <= codes(f"{m}/agvs/{{agv_id}}", "put")
    assert {"204", "404"} <= codes(f"{m}/agvs/{{agv_id}}", "delete")
    assert "text/event-stream" in doc["paths"][f"{m}/events"]["get"]["responses"]["200"][
        "content"]
    for path in ("/healthz", "/readyz", "/"):
        assert "200" in codes(path, "get")


def test_errors_are_problem_json(doc: dict[str, Any]) -> None:
    for path, method, op in operations(doc):
        for code, response in op["responses"].items():
            if int(code) >= 400:
                assert list(response["content"]) == ["application/problem+json"], (
                    path, method, code)
                ref = response["content"]["application/problem+json"]["schema"]["$ref"]
                assert ref.endswith("/ValidationProblem" if code == "422" else "/Problem")
    schemas = doc["components"]["schemas"]
    assert "HTTPValidationError" not in schemas
    assert set(schemas["Problem"]["required"]) == {"type", "title", "status", "detail"}
    assert "errors" in schemas["ValidationProblem"]["properties"]


def test_security_on_v1_only(doc: dict[str, Any]) -> None:
    assert doc["components"]["securitySchemes"]["bearerAuth"]["scheme"] == "bearer"
    for path, method, op in operations(doc):
        if path.startswith("/v1"):
            assert op["security"] == [{"bearerAuth": []}], (path, method)
            assert {"401", "403"} <= set(op["responses"])
        else:
            assert "security" not in op, (path, method)


def test_request_schemas_have_examples(doc: dict[str, Any]) -> None:
    schemas = doc["components"]["schemas"]
    for _path, _method, op in operations(doc):
        body = op.get("requestBody")
        if body is None:
            continue
        ref = body["content"]["application/json"]["schema"]["$ref"].rsplit("/", 1)[-1]
        assert ref.endswith(("Create", "Update")), ref  # XCreate, or XUpdate for a PATCH
        assert schemas[ref].get("examples"), ref
    route_example = schemas["RouteCreate"]["examples"][0]
    assert route_example == {"agv_id": "AGV2", "start": 1, "goal": 8, "start_time": 0.0,
                             "start_heading": "E", "algorithm": "sipp",
                             "heuristic": "exact", "dry_run": False}
    assert schemas["MapCreate"]["examples"][0]["grid"]["rows"] == 8
    # The examples are valid requests.
    from app.schemas import AgvCreate, MapCreate, ProgressCreate, ReservationCreate, RouteCreate

    for model in (MapCreate, RouteCreate, ReservationCreate, AgvCreate, ProgressCreate):
        for example in schemas[model.__name__]["examples"]:
            model.model_validate(example)


def test_created_responses_document_location(doc: dict[str, Any]) -> None:
    for path, method, op in operations(doc):
        if "201" in op["responses"]:
            assert "Location" in op["responses"]["201"]["headers"], (path, method)
