"""The protections of server.api.security (threat model: docs/security.md).

Security headers and the console's CSP, the Host check against DNS rebinding (400), the
upload cap (413 before the body is read, on any route), the lease rate limit (429 with
Retry-After), the constant-time token check, CORS closed by default, the 500 of an
unhandled exception, and the settings that tune them.
"""

from __future__ import annotations

import asyncio
import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse

from cli.main import main
from server.api.responses import install_error_handlers
from server.api.security import (
    CONSOLE_CSP,
    DOCS_CSP,
    VIEW3D_CSP,
    RateLimiter,
    host_name,
    install_security,
    token_matches,
)
from server.app import build_openapi, create_app, default_web_dir
from server.settings import LOOPBACK_HOST_NAMES, SettingsError, load_settings
from server.ws import PROTOCOL
from tests.server.conftest import AUTH, TOKEN, make_client

BASE_HEADERS = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "SAMEORIGIN",
}
KIB = 1024


def _assert_protected(headers: Any, csp: str = CONSOLE_CSP) -> None:
    for name, value in BASE_HEADERS.items():
        assert headers.get(name) == value, name
    assert headers.get("content-security-policy") == csp


# -- headers ----------------------------------------------------------------------------


def test_every_answer_carries_the_security_headers(client: TestClient) -> None:
    for r in (
        client.get("/api/state"),  # JSON
        client.get("/api/grid"),  # binary (or 404 before the first cycle)
        client.get("/api/no-such-thing"),  # 404 from the router
        client.put("/api/run/speed", json={"speed": 3}, headers=AUTH),  # 422
        client.post("/api/run/start"),  # 401: no token
        client.get("/openapi.json"),
    ):
        _assert_protected(r.headers)
    r = client.get("/api/no-such-thing")
    assert r.status_code == 404 and r.json()["type"] == "error"
    assert "/openapi.json" in r.json()["detail"]


def test_docs_and_3d_view_get_the_policies_they_need(client: TestClient) -> None:
    docs = client.get("/docs")
    assert docs.status_code == 200
    _assert_protected(docs.headers, DOCS_CSP)
    view = client.get("/view3d/")  # the 3D view is off in tests: 404, still protected
    _assert_protected(view.headers, VIEW3D_CSP)
    for csp in (CONSOLE_CSP, DOCS_CSP, VIEW3D_CSP):
        assert "frame-ancestors 'self'" in csp


def test_console_csp_allows_only_what_the_page_uses() -> None:
    assert "script-src 'self';" in CONSOLE_CSP and "'unsafe-inline'" not in CONSOLE_CSP
    assert "'unsafe-eval'" not in CONSOLE_CSP
    assert "connect-src 'self' ws: wss:" in CONSOLE_CSP  # the websocket /ws
    assert "frame-src 'self'" in CONSOLE_CSP  # the 3D view's iframe at /view3d/


def _built_page() -> Path:
    index = default_web_dir() / "index.html"
    if not index.is_file():
        pytest.fail("the web app is not built: run `make web` (make test does it first)")
    return index


def test_console_page_loads_with_the_csp_and_has_nothing_inline(tmp_path: Path) -> None:
    """GET / serves the built page under the CSP, and the page needs nothing the CSP
    forbids: no inline scripts, styles or event handlers, only same-origin assets."""
    index = _built_page()
    with make_client(tmp_path) as c:
        page = c.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        _assert_protected(page.headers)
        html = page.text
        assert html == index.read_text(encoding="utf-8")
        assets = re.findall(r'(?:src|href)="(\./assets/[^"]+)"', html)
        assert any(a.endswith(".js") for a in assets), "the page loads its script"
        for asset in assets:
            r = c.get(asset.removeprefix("."))
            assert r.status_code == 200, asset
            _assert_protected(r.headers)
    scripts = re.findall(r"<script\b([^>]*)>(.*?)</script>", html, flags=re.S)
    assert scripts and all("src=" in attrs and not body.strip() for attrs, body in scripts)
    assert "<style" not in html.lower()
    assert not re.search(r"\sstyle\s*=", html, flags=re.I)
    assert not re.search(r"\son[a-z]+\s*=", html, flags=re.I)
    for url in re.findall(r'(?:src|href)="([^"]+)"', html):
        assert url.startswith(("./", "/", "data:")), f"{url}: not same-origin"


# -- uploads ----------------------------------------------------------------------------


def _small_cap_app(tmp_path: Path) -> FastAPI:
    # 16 KiB: max_upload_mb is in MiB
    flags = {"token": TOKEN, "maps_dir": str(tmp_path), "max_upload_mb": 16 / 1024}
    return create_app(load_settings(flags, {}))


def _call(
    app: FastAPI,
    path: str,
    headers: dict[str, str],
    chunks: Iterator[bytes],
    method: str = "POST",
) -> tuple[int, dict[str, str], dict[str, Any], int]:
    """One HTTP request straight through ASGI, the body fed chunk by chunk; returns the
    status, headers, JSON body and how many body chunks the app asked for."""
    pulled = 0
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        nonlocal pulled
        chunk = next(chunks, None)
        if chunk is None:
            return {"type": "http.request", "body": b"", "more_body": False}
        pulled += 1
        return {"type": "http.request", "body": chunk, "more_body": True}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": method,
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "query_string": b"format=.json",
        "root_path": "",
        # A loopback Host unless the test gives one; an empty value leaves the header out.
        "headers": [
            (k.lower().encode(), v.encode())
            for k, v in {"host": "127.0.0.1:8000", **headers}.items()
            if v
        ],
        "client": ("127.0.0.1", 40000),
        "server": ("127.0.0.1", 8000),
    }
    asyncio.run(app(scope, receive, send))
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    out_headers = {k.decode().lower(): v.decode() for k, v in start["headers"]}
    return start["status"], out_headers, json.loads(body), pulled


def _chunks(count: int, chunk_size: int) -> Iterator[bytes]:
    """A body of ``count`` chunks: finite, so that a broken cap fails the test (every
    chunk read) instead of hanging it."""
    for _ in range(count):
        yield b" " * chunk_size


def test_declared_oversized_upload_is_refused_before_reading(tmp_path: Path) -> None:
    app = _small_cap_app(tmp_path)
    headers = {
        "authorization": f"Bearer {TOKEN}",
        "content-type": "application/octet-stream",
        "content-length": str(10**9),
    }
    status, out, body, pulled = _call(app, "/api/maps/huge/import", headers, _chunks(64, 4 * KIB))
    assert status == 413 and pulled == 0  # not one byte was read
    assert body["type"] == "error" and "NFNAV_MAX_UPLOAD_MB" in body["detail"]
    assert "1000000000 bytes" in body["detail"]
    _assert_protected(out)
    assert not list(tmp_path.iterdir())  # nothing stored


def test_streamed_oversized_upload_stops_at_the_cap(tmp_path: Path) -> None:
    app = _small_cap_app(tmp_path)
    headers = {"authorization": f"Bearer {TOKEN}", "content-type": "application/octet-stream"}
    status, _out, body, pulled = _call(app, "/api/maps/huge/import", headers, _chunks(64, 4 * KIB))
    assert status == 413 and "send a smaller file" in body["detail"]
    assert pulled <= 16 // 4 + 1  # reading stopped as soon as the cap was passed
    assert not list(tmp_path.iterdir())


def test_a_body_sent_to_a_bodyless_route_gets_the_declared_413(tmp_path: Path) -> None:
    app = _small_cap_app(tmp_path)
    headers = {"content-type": "application/json", "content-length": str(10**6)}
    status, out, body, pulled = _call(app, "/api/state", headers, _chunks(64, 4 * KIB), "GET")
    assert status == 413 and pulled == 0 and "NFNAV_MAX_UPLOAD_MB" in body["detail"]
    _assert_protected(out)
    # ... and the OpenAPI says so, there and on every other operation (schemathesis checks
    # every answer's status against it).
    paths = build_openapi()["paths"]
    assert (
        "ErrorOut"
        in paths["/api/state"]["get"]["responses"]["413"]["content"]["application/json"]["schema"][
            "$ref"
        ]
    )
    undeclared = [
        f"{method} {path}"
        for path, item in paths.items()
        for method, op in item.items()
        if not {"400", "413"} <= set(op["responses"])
    ]
    assert undeclared == []


def test_oversized_json_body_and_import_through_http(tmp_path: Path) -> None:
    with TestClient(_small_cap_app(tmp_path)) as c:
        doc = c.get("/api/maps/cluttered").json()
        padded = {**doc, "description": "x" * (20 * KIB)}
        r = c.put("/api/maps/padded", json=padded, headers=AUTH)
        assert r.status_code == 413 and "limit" in r.json()["detail"]
        r = c.post(
            "/api/maps/big/import",
            content=json.dumps(padded).encode(),
            params={"format": ".json"},
            headers={**AUTH, "Content-Type": "application/octet-stream"},
        )
        assert r.status_code == 413
        assert not list(tmp_path.iterdir())
        # under the cap, the same routes work
        r = c.post(
            "/api/maps/small/import",
            content=json.dumps({**doc, "name": "small"}).encode(),
            params={"format": ".json"},
            headers={**AUTH, "Content-Type": "application/octet-stream"},
        )
        assert r.status_code == 201, r.text
        assert (tmp_path / "small.json").is_file()


# -- the lease rate limit ---------------------------------------------------------------


def test_lease_spam_gets_429_with_retry_after(tmp_path: Path) -> None:
    with make_client(tmp_path, lease_burst=3, lease_rate_per_s=0.01) as c:
        answers = [c.post("/api/lease", json={"name": "a"}, headers=AUTH) for _ in range(3)]
        assert [r.status_code for r in answers] == [200, 200, 200]  # the burst
        r = c.post("/api/lease/takeover", json={"name": "a"}, headers=AUTH)
        assert r.status_code == 429
        assert r.json()["type"] == "error" and "wait" in r.json()["detail"]
        assert "NFNAV_LEASE_RATE_PER_S" in r.json()["detail"]
        assert int(r.headers["retry-after"]) >= 1
        # wrong tokens are limited too (guessing is slow), and reading is not limited
        assert c.delete("/api/lease", headers={"Authorization": "Bearer nope"}).status_code == 429
        assert all(c.get("/api/lease").status_code == 200 for _ in range(5))
        assert c.post("/api/run/stop").status_code == 200  # stop is never limited


def test_rate_limiter_refills_per_key() -> None:
    now_s = [100.0]
    limiter = RateLimiter(rate_per_s=2.0, burst=2, clock=lambda: now_s[0])
    assert limiter.take("a") == 0.0 and limiter.take("a") == 0.0
    assert limiter.take("a") == pytest.approx(0.5)  # one token comes back in 0.5 s
    assert limiter.take("b") == 0.0  # another address has its own bucket
    now_s[0] += 0.5
    assert limiter.take("a") == 0.0
    now_s[0] += 60.0
    assert [limiter.take("a") for _ in range(3)] == [0.0, 0.0, pytest.approx(0.5)]  # the burst


def test_rate_limiter_keeps_a_bounded_number_of_addresses() -> None:
    now_s = [0.0]
    limiter = RateLimiter(rate_per_s=1.0, burst=1, clock=lambda: now_s[0], max_keys=8)
    for i in range(100):
        now_s[0] += 0.01
        limiter.take(f"10.0.0.{i}")
    assert len(limiter) <= 8


# -- the token --------------------------------------------------------------------------


def test_token_matches_only_the_token() -> None:
    assert token_matches(TOKEN, TOKEN)
    for wrong in ("", "test-tokeN", "test-toke", "test-token-longer", "x", "tëst-token"):
        assert not token_matches(wrong, TOKEN), wrong
    assert not token_matches(None, TOKEN)
    assert not token_matches("", "")  # an empty expected token matches nothing


@pytest.mark.parametrize(
    ("authorization", "status"),
    [
        (f"Bearer {TOKEN}", 200),
        (f"bearer   {TOKEN}", 200),
        ("Bearer test-tokeX", 401),  # same length, last character differs
        ("Bearer test", 401),  # a prefix
        (f"Bearer {TOKEN}{TOKEN}", 401),  # longer
        ("Bearer ", 401),
        (f"Basic {TOKEN}", 401),
        ("", 401),
    ],
)
def test_control_needs_exactly_the_token(
    client: TestClient, authorization: str, status: int
) -> None:
    headers = {"X-Nfnav-Client": "operator"}
    if authorization:
        headers["Authorization"] = authorization
    r = client.post("/api/run/pause", headers=headers)
    assert r.status_code == status, r.text
    if status == 401:
        assert "Authorization: Bearer" in r.json()["detail"]


def test_remote_websocket_needs_exactly_the_token(tmp_path: Path) -> None:
    from starlette.websockets import WebSocketDisconnect

    flags = {"token": TOKEN, "maps_dir": str(tmp_path), "host": "0.0.0.0"}  # on the LAN
    app = create_app(load_settings(flags, {}))
    with TestClient(app, client=("192.0.2.7", 5000)) as remote:
        for token in ("", "test-tokeX", TOKEN + "x"):
            with (
                pytest.raises(WebSocketDisconnect) as refused,
                remote.websocket_connect(f"/ws?token={token}", subprotocols=["nfnav.v1"]) as ws,
            ):
                ws.receive_text()
            assert refused.value.code == 1008
        with remote.websocket_connect(f"/ws?token={TOKEN}", subprotocols=["nfnav.v1"]) as ws:
            assert json.loads(ws.receive_text())["type"] == "snapshot"


# -- the Host header (DNS rebinding) -----------------------------------------------------


def _refused_host(r: Any, name: str, csp: str = CONSOLE_CSP) -> None:
    assert r.status_code == 400, r.text
    body = r.json()
    assert body["type"] == "error" and f"host {name!r}" in body["detail"]
    assert f"--allowed-hosts {name}" in body["detail"]
    _assert_protected(r.headers, csp)


def test_a_loopback_console_answers_only_to_loopback_names(client: TestClient) -> None:
    """A page of another site that rebinds its name to 127.0.0.1 sends its own name as Host:
    refused, for watching, acting, the stop and the page alike."""
    for host in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example", "localhost.a"):
        name = host.split(":")[0]
        _refused_host(client.get("/api/state", headers={"Host": host}), name)
    _refused_host(client.get("/", headers={"Host": "evil.example"}), "evil.example")
    _refused_host(client.post("/api/run/stop", headers={"Host": "evil.example"}), "evil.example")
    r = client.post("/api/run/start", headers={**AUTH, "Host": "evil.example:8000"})
    _refused_host(r, "evil.example")
    for host in ("localhost", "localhost:8000", "LocalHost.:80", "127.0.0.1:1234", "[::1]:8000"):
        assert client.get("/api/state", headers={"Host": host}).status_code == 200, host


def test_malformed_or_missing_host_is_refused_in_words(client: TestClient) -> None:
    r = client.get("/api/state", headers={"Host": "evil.example:80:80"})
    assert r.status_code == 400 and "is not a host name with an optional port" in r.text
    _assert_protected(r.headers)
    # Without a Host header (straight through ASGI: HTTP clients always send one).
    app = client.app
    assert isinstance(app, FastAPI)
    status, _out, body, _pulled = _call(app, "/api/state", {"host": ""}, iter([]), "GET")
    assert status == 400 and "send the name you reach the console by" in body["detail"]


def test_the_host_check_guards_the_websockets(client: TestClient) -> None:
    for path, csp in (("/ws", CONSOLE_CSP), ("/view3d", VIEW3D_CSP)):
        with (
            pytest.raises(WebSocketDenialResponse) as refused,
            client.websocket_connect(
                path, subprotocols=[PROTOCOL], headers={"Host": "evil.example:8000"}
            ),
        ):
            pass
        _refused_host(refused.value, "evil.example", csp)  # an HTTP answer, with the headers
    headers = {"Host": "127.0.0.1:8000"}
    with client.websocket_connect("/ws", subprotocols=[PROTOCOL], headers=headers) as ws:
        assert ws.receive_json()["type"] == "snapshot"


def test_a_server_without_websocket_denials_gets_a_close(client: TestClient) -> None:
    """A server that cannot answer a handshake with HTTP (no websocket.http.response
    extension) gets the handshake closed, which it sends as 403."""
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        return {"type": "websocket.connect"}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {
        "type": "websocket",
        "asgi": {"version": "3.0"},
        "scheme": "ws",
        "path": "/ws",
        "raw_path": b"/ws",
        "query_string": b"",
        "root_path": "",
        "headers": [(b"host", b"evil.example")],
        "client": ("127.0.0.1", 40000),
        "server": ("127.0.0.1", 8000),
        "subprotocols": [PROTOCOL],
    }
    asyncio.run(client.app(scope, receive, send))
    assert sent == [{"type": "websocket.close", "code": 1008, "reason": "host not allowed"}]


def test_only_the_in_process_test_client_may_say_testserver(tmp_path: Path) -> None:
    """Starlette's TestClient and schemathesis send 'Host: testserver' from the pseudo
    address 'testclient'; from a real address that name is refused like any other."""
    app = create_app(load_settings({"token": TOKEN, "maps_dir": str(tmp_path)}, {}))
    with TestClient(app) as local:
        assert local.get("/api/state").status_code == 200
        real = TestClient(app, client=("127.0.0.1", 40000))
        _refused_host(real.get("/api/state"), "testserver")
        assert real.get("/api/state", headers={"Host": "127.0.0.1:8000"}).status_code == 200


def test_a_lan_console_answers_to_any_name_unless_they_are_listed(tmp_path: Path) -> None:
    with make_client(tmp_path, host="0.0.0.0") as c:
        assert c.get("/api/state", headers={"Host": "robot.lan:8000"}).status_code == 200
        assert c.get("/api/state", headers={"Host": "192.168.1.20"}).status_code == 200
    with make_client(tmp_path, host="192.168.1.20", allowed_hosts="Robot.LAN") as c:
        for host in ("robot.lan:8000", "192.168.1.20:8000", "localhost:8000"):
            assert c.get("/api/state", headers={"Host": host}).status_code == 200, host
        _refused_host(c.get("/api/state", headers={"Host": "other.lan"}), "other.lan")


def test_host_names_are_read_without_port_case_or_brackets() -> None:
    assert host_name("Robot.LAN.:8000") == "robot.lan"
    assert host_name("[::1]:8000") == host_name("[0:0:0:0:0:0:0:1]") == "::1"
    assert host_name("127.0.0.1") == "127.0.0.1"
    malformed = (None, "", "*", "::1", "a:b", "a:", "a:８０", "[::1", "[::1]x", "a b", "a/b")
    for bad in (*malformed, "\u212aey.lan"):  # the Kelvin sign: lower() makes it "k"
        assert host_name(bad) is None, bad


def test_allowed_hosts_settings_from_the_bind_address_flags_and_environment() -> None:
    assert load_settings({}, {}).allowed_hosts == LOOPBACK_HOST_NAMES
    assert load_settings({"host": "::1"}, {}).allowed_hosts == LOOPBACK_HOST_NAMES
    lan = {"host": "0.0.0.0", "token": TOKEN}
    assert load_settings(lan, {}).allowed_hosts == ("*",)
    env = {"NFNAV_ALLOWED_HOSTS": "Robot.LAN., [FE80::1], robot.lan"}
    s = load_settings({"host": "192.168.1.20", "token": TOKEN}, env)
    assert s.allowed_hosts == (*LOOPBACK_HOST_NAMES, "192.168.1.20", "robot.lan", "fe80::1")
    assert load_settings({"allowed_hosts": "a.lan"}, env).allowed_hosts[-1] == "a.lan"  # flag
    for bad in ("http://robot.lan", "robot.lan:8000", "robot lan", "robot.lan/x"):
        with pytest.raises(SettingsError, match="without scheme, path or port"):
            load_settings({"allowed_hosts": bad}, {})


def test_serve_takes_allowed_hosts_from_its_flag(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--allowed-hosts", "http://robot.lan", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "allowed_hosts 'http://robot.lan'" in err and "robot.lan,192.168.1.20" in err


# -- an unhandled exception ----------------------------------------------------------------


def test_an_unhandled_exception_is_a_500_in_the_error_shape_with_the_headers() -> None:
    """Starlette answers it from its outermost layer, outside every middleware: the
    project's stack, applied to a small app with a route that fails."""
    app = FastAPI()
    install_error_handlers(app)
    install_security(app, load_settings({}, {}))

    @app.get("/api/fails")
    async def fails() -> None:
        raise RuntimeError("secret detail from /etc/nfnav")

    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/api/fails")
        assert r.status_code == 500 and r.headers["content-type"] == "application/json"
        body = r.json()
        assert body["type"] == "error" and "GET /api/fails" in body["detail"]
        assert "log" in body["detail"] and "report it" in body["detail"]
        assert "secret" not in r.text and "Traceback" not in r.text
        assert "RuntimeError" not in r.text
        _assert_protected(r.headers)
        with pytest.raises(RuntimeError, match="secret"):  # raised on to the server's log
            TestClient(app).get("/api/fails")


def test_the_console_installs_the_500_answer(client: TestClient) -> None:
    app = client.app
    assert isinstance(app, FastAPI) and Exception in app.exception_handlers


# -- CORS -------------------------------------------------------------------------------


def test_no_cors_headers_for_a_foreign_origin_by_default(client: TestClient) -> None:
    evil = {"Origin": "http://evil.example"}
    r = client.get("/api/state", headers=evil)
    assert r.status_code == 200
    assert not any(k.lower().startswith("access-control-") for k in r.headers)
    pre = client.options(
        "/api/run/start",
        headers={**evil, "Access-Control-Request-Method": "POST"},
    )
    assert "access-control-allow-origin" not in pre.headers


def test_cors_opens_only_to_the_listed_origins(tmp_path: Path) -> None:
    friend = "http://192.168.1.20:8000"
    with make_client(tmp_path, cors_origins=friend) as c:
        r = c.get("/api/state", headers={"Origin": friend})
        assert r.headers["access-control-allow-origin"] == friend
        r = c.get("/api/state", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in r.headers
        pre = c.options(
            "/api/run/start",
            headers={
                "Origin": friend,
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "authorization",
            },
        )
        assert pre.status_code == 200 and pre.headers["access-control-allow-origin"] == friend
        _assert_protected(pre.headers)


# -- settings ---------------------------------------------------------------------------


def test_limit_settings_from_flags_and_environment() -> None:
    s = load_settings({}, {})
    assert (s.max_upload_mb, s.lease_burst, s.lease_rate_per_s, s.cors_origins) == (
        20.0,
        10,
        1.0,
        (),
    )
    env = {
        "NFNAV_MAX_UPLOAD_MB": "5",
        "NFNAV_LEASE_BURST": "4",
        "NFNAV_LEASE_RATE_PER_S": "0.5",
        "NFNAV_CORS_ORIGINS": "http://a.example:8000, https://b.example",
    }
    s = load_settings({}, env)
    assert (s.max_upload_mb, s.lease_burst, s.lease_rate_per_s) == (5.0, 4, 0.5)
    assert s.cors_origins == ("http://a.example:8000", "https://b.example")
    assert load_settings({"max_upload_mb": "2"}, env).max_upload_mb == 2.0  # a flag wins


@pytest.mark.parametrize(
    ("env", "words"),
    [
        ({"NFNAV_MAX_UPLOAD_MB": "0"}, "max_upload_mb"),
        ({"NFNAV_MAX_UPLOAD_MB": "big"}, "positive number"),
        ({"NFNAV_LEASE_BURST": "2.5"}, "whole number"),
        ({"NFNAV_LEASE_RATE_PER_S": "-1"}, "lease_rate_per_s"),
        ({"NFNAV_CORS_ORIGINS": "*"}, "list the origins"),
        ({"NFNAV_CORS_ORIGINS": "evil.example"}, "scheme://host"),
        ({"NFNAV_CORS_ORIGINS": "http://a.example/path"}, "without a path"),
    ],
)
def test_bad_limit_settings_say_what_to_give(env: dict[str, str], words: str) -> None:
    with pytest.raises(SettingsError, match=re.escape(words)):
        load_settings({}, env)
