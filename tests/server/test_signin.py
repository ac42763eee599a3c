"""The token leaves URLs after the first page load: ``/?token=T`` sets an HttpOnly,
SameSite=Strict cookie and redirects to ``/``; REST, the websocket and the 3D view accept the
cookie (or ``Authorization: Bearer``), and nothing the server logs carries the token."""

from __future__ import annotations

import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.ws import PROTOCOL
from tests.server.conftest import TOKEN, make_client

REMOTE = ("192.0.2.7", 5000)  # a viewer on another machine (TEST-NET address)
LAN = "0.0.0.0"  # so the console is bound where another machine reaches it (any Host name)


def test_the_page_turns_the_token_into_a_cookie_and_drops_it_from_the_url(
    tmp_path: Path,
) -> None:
    with make_client(tmp_path, host=LAN) as client:
        remote = TestClient(client.app, client=REMOTE)
        r = remote.get(f"/?token={TOKEN}&panel=3d", follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"] == "/?panel=3d"
        cookie = r.headers["set-cookie"]
        assert cookie.startswith(f"nfnav_token={TOKEN};")
        assert "HttpOnly" in cookie and "samesite=strict" in cookie.lower() and "Path=/" in cookie
        page = remote.get("/?panel=3d")
        assert page.status_code == 200 and "<html" in page.text.lower()
        # A wrong token: the same redirect, no cookie.
        wrong = TestClient(client.app, client=REMOTE)
        r = wrong.get("/?token=not-it", follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"] == "/"
        assert "set-cookie" not in r.headers


def test_the_cookie_lets_a_remote_browser_watch_and_act(tmp_path: Path) -> None:
    with make_client(tmp_path, host=LAN) as client:
        stranger = TestClient(client.app, client=REMOTE)
        assert stranger.get("/api/state").status_code == 401
        r = stranger.post("/api/run/start", headers={"X-Nfnav-Client": "b"})
        assert r.status_code == 401 and "token" in r.json()["detail"]
        browser = TestClient(client.app, client=REMOTE)
        browser.get(f"/?token={TOKEN}")
        assert browser.get("/api/state").status_code == 200
        assert browser.post("/api/run/start", headers={"X-Nfnav-Client": "b"}).status_code == 200
        with browser.websocket_connect("/ws", subprotocols=[PROTOCOL]) as ws:
            assert ws.receive_json()["type"] == "snapshot"


def test_the_websocket_takes_the_token_from_a_header_and_refuses_without(
    tmp_path: Path,
) -> None:
    with make_client(tmp_path, host=LAN) as client:
        remote = TestClient(client.app, client=REMOTE)
        with remote.websocket_connect(
            "/ws", subprotocols=[PROTOCOL], headers={"Authorization": f"Bearer {TOKEN}"}
        ) as ws:
            assert ws.receive_json()["type"] == "snapshot"
        with (
            pytest.raises(WebSocketDisconnect) as refused,
            remote.websocket_connect("/ws", subprotocols=[PROTOCOL]) as ws,
        ):
            ws.receive_json()
        assert refused.value.code == 1008 and "token" in refused.value.reason


def test_no_token_in_the_server_log(tmp_path: Path) -> None:
    """A whole browser-like session against ``nfnav serve`` (page with the token, REST and
    the websocket on the cookie, a refused wrong token): the log never shows the token."""
    import httpx
    from websockets.sync.client import connect

    token = "tok-" + "7" * 20
    nfnav = Path(sys.executable).with_name("nfnav")
    log = tmp_path / "serve.log"
    with (
        log.open("w") as err,
        subprocess.Popen(
            [
                str(nfnav),
                "serve",
                "--port",
                "0",
                "--no-3d",
                "--token",
                token,
                "--maps-dir",
                str(tmp_path),
            ],
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
            cwd=tmp_path,
        ) as proc,  # fmt: skip
    ):
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            assert line.startswith("nfnav console: http://"), log.read_text()
            base = line.split()[2].split("/?")[0]
            deadline = time.monotonic() + 60.0
            while True:
                try:
                    urllib.request.urlopen(base + "/api/session", timeout=5).close()
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            with httpx.Client(base_url=base, follow_redirects=True) as browser:
                assert browser.get(f"/?token={token}").status_code == 200
                assert browser.cookies.get("nfnav_token") == token
                assert browser.post("/api/run/start").status_code == 200
                assert browser.post("/api/run/stop").status_code == 200
                browser.get("/?token=wrong-" + token)
                assert browser.get("/no/such/page").status_code == 404
                cookie = f"nfnav_token={token}"
            ws_url = base.replace("http", "ws", 1) + "/ws"
            with connect(ws_url, subprotocols=[PROTOCOL], additional_headers={"Cookie": cookie},  # type: ignore[list-item]
                         open_timeout=30) as ws:  # fmt: skip
                assert '"snapshot"' in str(ws.recv(timeout=30))
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    text = log.read_text()
    assert token not in text, text
