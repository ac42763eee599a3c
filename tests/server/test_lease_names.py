"""The lease holder's name is shown to every viewer and written to logs: the API takes it
only when it fits on one line without control characters (server.schemas, 422 otherwise),
and the OpenAPI says so (maxLength and pattern of LeaseIn.name)."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from server.app import build_openapi
from server.schemas import DISPLAY_NAME_PATTERN, display_name_problem
from tests.server.conftest import AUTH


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("eve\nroot took control", "must not contain a line break (U+000A at character 3)"),
        ("eve\r", "a line break (U+000D"),
        ("line\u2028two", "a line break (U+2028"),
        ("\x1b[31mred", "a control character (U+001B at character 0)"),
        ("tab\there", "a control character (U+0009"),
        ("nul\x00", "a control character (U+0000"),
        ("c1\x9b31m", "a control character (U+009B"),
        ("\u202eevil", "a bidirectional control character (U+202E"),
        ("x" * 65, "at most 64 characters"),
    ],
)
def test_unfit_names_are_refused_saying_what_is_wrong(
    client: TestClient, name: str, words: str
) -> None:
    for path in ("/api/lease", "/api/lease/takeover"):
        r = client.post(path, json={"name": name}, headers=AUTH)
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert detail.startswith("body field name: ") and words in detail, detail
    lease = client.get("/api/lease").json()
    assert lease["holder"] is None and lease["holder_name"] == ""  # nothing was shown


def test_fit_names_are_taken_and_shown_as_given(client: TestClient) -> None:
    name = "Ana (2nd shift) — café ✓ 测试"
    r = client.post("/api/lease", json={"name": name}, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["holder_name"] == name
    assert client.get("/api/state").json()["lease"]["holder_name"] == name
    r = client.post("/api/lease/takeover", json={"name": "x" * 64}, headers=AUTH)
    assert r.status_code == 200 and r.json()["holder_name"] == "x" * 64


def test_the_client_header_follows_the_same_rule(client: TestClient) -> None:
    """Without a name, the X-Nfnav-Client header is what viewers are shown."""
    r = client.post("/api/lease", json={}, headers={**AUTH, "X-Nfnav-Client": "op\tintruder"})
    assert r.status_code == 422
    assert "header X-Nfnav-Client: must not contain a control character" in r.json()["detail"]
    r = client.post("/api/lease", json={}, headers={**AUTH, "X-Nfnav-Client": "console-2"})
    assert r.status_code == 200 and r.json()["holder_name"] == "console-2"


def test_the_openapi_shows_the_rule_and_it_is_the_one_applied() -> None:
    doc = build_openapi()
    name = doc["components"]["schemas"]["LeaseIn"]["properties"]["name"]
    assert name["maxLength"] == 64 and name["pattern"] == DISPLAY_NAME_PATTERN
    header = next(
        p
        for p in doc["paths"]["/api/lease"]["post"]["parameters"]
        if p["name"].lower() == "x-nfnav-client"
    )
    assert header["schema"]["pattern"] == DISPLAY_NAME_PATTERN
    # The pattern (what a generated client checks) and the server's check agree.
    pattern = re.compile(DISPLAY_NAME_PATTERN)
    for code in [*range(0x00, 0x250), *range(0x600, 0x640), *range(0x2000, 0x2080)]:
        text = f"a{chr(code)}b"
        assert (pattern.search(text) is None) == (display_name_problem(text) is not None), code
