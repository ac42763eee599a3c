"""OpenAPI stays the contract: the client's route table against the server's schema.

Every (method, path) in ``client.routes.ROUTES`` is an operation of the OpenAPI document,
with the request body, the success answer and the query parameters the table says; every
operation of the document is in ``ROUTES`` or in ``NOT_COVERED`` (with a reason); and the
client's code calls exactly the routes of the table, by name, and no path of its own.
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import pytest

import client
from client.routes import NOT_COVERED, PROTOCOL, ROUTES, WEBSOCKET_PATH, Route
from server.app import build_openapi

CLIENT_DIR = Path(client.__file__).parent
HTTP_METHODS = {"get", "put", "post", "delete", "patch", "head", "options"}


@pytest.fixture(scope="module")
def openapi() -> dict[str, Any]:
    return build_openapi()


def operations(doc: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    return {
        (method.upper(), path): op
        for path, item in doc["paths"].items()
        for method, op in item.items()
        if method in HTTP_METHODS
    }


def ref_name(schema: dict[str, Any] | None) -> str | None:
    """The component a schema refers to (``#/components/schemas/X`` -> ``X``)."""
    if not schema:
        return None
    ref = schema.get("$ref")
    return ref.rsplit("/", 1)[-1] if isinstance(ref, str) else None


def test_every_client_route_is_an_operation(openapi: dict[str, Any]) -> None:
    ops = operations(openapi)
    missing = {k: (r.method, r.path) for k, r in ROUTES.items() if (r.method, r.path) not in ops}
    assert not missing, f"the client calls routes the server does not have: {missing}"
    pairs = [(r.method, r.path) for r in ROUTES.values()]
    assert len(pairs) == len(set(pairs)), "one operation under two names in ROUTES"


def test_every_operation_is_covered_or_excluded_with_a_reason(openapi: dict[str, Any]) -> None:
    used = {(r.method, r.path) for r in ROUTES.values()}
    ops = set(operations(openapi))
    uncovered = sorted(ops - used - set(NOT_COVERED))
    assert not uncovered, (
        f"server operations neither in client.routes.ROUTES nor in NOT_COVERED: {uncovered}"
    )
    stale = sorted(set(NOT_COVERED) - ops)
    assert not stale, f"NOT_COVERED lists operations the server no longer has: {stale}"
    both = sorted(set(NOT_COVERED) & used)
    assert not both, f"in ROUTES and NOT_COVERED at once: {both}"
    assert all(reason.strip() for reason in NOT_COVERED.values())


@pytest.mark.parametrize("key", sorted(ROUTES))
def test_bodies_answers_and_queries_match(openapi: dict[str, Any], key: str) -> None:
    route: Route = ROUTES[key]
    op = operations(openapi)[(route.method, route.path)]
    body_schema = op.get("requestBody", {}).get("content", {}).get("application/json", {})
    declared_body = ref_name(body_schema.get("schema"))
    if route.body is not None:
        assert declared_body == route.body.__name__, f"{key}: the server takes {declared_body}"
    else:
        assert declared_body is None, f"{key}: the server takes a {declared_body} body"
    if route.response is not None:
        ok = next(v for code, v in op["responses"].items() if code.startswith("2"))
        schema = ok.get("content", {}).get("application/json", {}).get("schema")
        assert ref_name(schema) == route.response.__name__, f"{key}: the server answers {schema}"
    params = {p["name"]: p["in"] for p in op.get("parameters", [])}
    for name in route.query:
        assert params.get(name) == "query", f"{key}: no query parameter {name!r}"
    for name in params:
        if params[name] == "path":
            assert f"{{{name}}}" in route.path


def _called_route_names() -> set[str]:
    """Route names the client's code passes to its request helpers."""
    names: set[str] = set()
    for path in CLIENT_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr in {"_send", "_json", "_model", "_send_document"}
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
            ):
                names.add(node.args[0].value)
    return names


def test_the_client_calls_exactly_the_table() -> None:
    called = _called_route_names()
    assert called == set(ROUTES), (
        f"called but not in ROUTES: {sorted(called - set(ROUTES))}; "
        f"in ROUTES but never called: {sorted(set(ROUTES) - called)}"
    )
    # No path spelled out elsewhere: the table is the one place the client names routes.
    for path in CLIENT_DIR.glob("*.py"):
        if path.name == "routes.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert not node.value.startswith("/api/"), f"{path.name}: {node.value!r}"


def test_the_websocket_is_the_servers() -> None:
    from server.ws import PROTOCOL as SERVER_PROTOCOL
    from server.ws import router

    assert PROTOCOL == SERVER_PROTOCOL
    assert WEBSOCKET_PATH in {getattr(r, "path", None) for r in router.routes}
