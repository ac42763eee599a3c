"""The REST API fuzzed from its own OpenAPI document: the schema tells the truth.

schemathesis drives the real app in process (its control loop running, as in
``nfnav serve``): every operation, valid and invalid requests, with the token and without,
then scenarios along the document's links (create a map -> load it -> start the run).
Every answer must pass not_a_server_error, status_code_conformance,
content_type_conformance and response_schema_conformance. Seeded, a bounded number of
examples; the longer run is ``python -m server.api_fuzz`` (docs/security.md).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from server.api_fuzz import TOKEN, _serving, fuzz_operations, fuzz_stateful, make_fuzz_app
from server.app import build_openapi
from tests.server.conftest import AUTH

EXAMPLES = 10  # per operation, generation mode and caller
SEED = 20240611


@pytest.fixture(scope="module")
def schema(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    app = make_fuzz_app(tmp_path_factory.mktemp("fuzz-maps"))
    with _serving(app) as loaded:
        yield loaded


def _report_text(first_failures: dict[str, str]) -> str:
    return "\n".join(f"- {k}: {v}" for k, v in sorted(first_failures.items()))


@pytest.mark.parametrize("token", [TOKEN, None], ids=["with-token", "without-token"])
def test_every_operation_answers_as_declared(schema: Any, token: str | None) -> None:
    report = fuzz_operations(schema, EXAMPLES, token, seed=SEED)
    assert report.failures == 0, _report_text(report.first_failures)
    assert report.operations == len(list(schema.get_all_operations())) >= 40
    assert report.requests >= 2 * report.operations  # both generation modes reached each
    assert report.by_status[422] > 0  # invalid requests were made, and refused
    if token is None:
        assert report.by_status[401] > 0  # actions without the token are refused
    else:
        assert sum(n for code, n in report.by_status.items() if code < 300) > report.operations


def test_scenarios_along_the_links_answer_as_declared(schema: Any) -> None:
    report = fuzz_stateful(schema, steps=12, token=TOKEN, seed=SEED)
    assert report.failures == 0, _report_text(report.first_failures)
    assert report.requests >= 12


def test_links_lead_from_a_new_map_to_a_run() -> None:
    paths = build_openapi()["paths"]
    created = paths["/api/maps/{name}"]["post"]["responses"]["201"]["links"]["LoadMap"]
    assert created["operationId"] == "load_map"
    assert created["parameters"] == {"name": "$request.path.name"}
    load = paths["/api/maps/{name}/load"]["post"]
    assert load["operationId"] == "load_map"
    assert load["responses"]["200"]["links"]["StartRun"]["operationId"] == "start_run"
    assert paths["/api/run/start"]["post"]["operationId"] == "start_run"


def test_every_error_is_declared_with_one_shape() -> None:
    doc = build_openapi()
    schemas = doc["components"]["schemas"]
    assert "HTTPValidationError" not in schemas and "ValidationError" not in schemas
    assert schemas["ErrorOut"]["required"] == ["detail"]
    for path, item in doc["paths"].items():
        for method, op in item.items():
            codes = {int(c) for c in op["responses"]}
            assert 401 in codes, f"{method} {path}"  # watching from another machine
            if method != "get":
                assert 422 in codes or path in ("/api/run/stop", "/api/run/estop"), path
            for code, answer in op["responses"].items():
                if int(code) >= 400:
                    ref = answer["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorOut"), f"{method} {path} {code}"
                    assert answer["description"], f"{method} {path} {code}"
    assert {400, 409, 413, 429} <= {int(c) for c in doc["paths"]["/api/lease"]["post"]["responses"]}
    headers = doc["paths"]["/api/lease"]["post"]["responses"]["429"]["headers"]
    assert "Retry-After" in headers


def test_validation_errors_say_what_to_change_in_words(client: TestClient) -> None:
    r = client.post("/api/teleop", json={"speed_mps": 7.0, "extra": 1}, headers=AUTH)
    assert r.status_code == 422 and r.json()["type"] == "error"
    detail = r.json()["detail"]
    assert isinstance(detail, str)
    assert "body field speed_mps: input should be less than or equal to 5 (got 7.0)" in detail
    assert "body field turn_rate_radps is required: add it" in detail
    assert "body field extra is not a field of this request: remove it" in detail
    r = client.put(
        "/api/run/speed",
        content=b"{not json",
        headers={**AUTH, "Content-Type": "application/json"},
    )
    assert r.status_code == 422 and "not valid JSON" in r.json()["detail"]
    r = client.put(
        "/api/run/speed",
        content=b'{"speed": "\xc3\x28"}',  # not UTF-8
        headers={**AUTH, "Content-Type": "application/json"},
    )
    assert r.status_code == 400 and "UTF-8" in r.json()["detail"]
    r = client.post("/api/maps/x/import?resolution_m=-1", content=b"{}", headers=AUTH)
    assert r.status_code == 422 and "query parameter resolution_m" in r.json()["detail"]


def test_non_finite_numbers_and_far_obstacles_are_refused(client: TestClient) -> None:
    r = client.put(
        "/api/world/goal",
        content=b'{"x_m": Infinity, "y_m": 0}',
        headers={**AUTH, "Content-Type": "application/json"},
    )
    assert r.status_code == 422 and "finite" in r.json()["detail"]
    far = {"kind": "circle", "points": [[1e308, 1e308]], "radius_m": 1.0}
    r = client.post("/api/world/obstacles", json=far, headers=AUTH)
    assert r.status_code == 422 and "far outside the bounds" in r.json()["detail"]
    doc = client.get("/api/maps/cluttered").json()
    huge = {**doc, "bounds": {"xmin": -1e5, "ymin": -1e5, "xmax": 1e5, "ymax": 1e5}}
    r = client.put("/api/maps/huge", json=huge, headers=AUTH)
    assert r.status_code == 422 and "at most 500 m" in r.json()["detail"]
    assert client.put("/api/world/goal", json={"x_m": 1.0, "y_m": 1.0}, headers=AUTH).is_success
