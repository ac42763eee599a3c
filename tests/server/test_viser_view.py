"""The 3D view: a real viser server on a free loopback port, fed by a running session."""

from __future__ import annotations

import math
import socket
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path
from urllib.parse import urlparse

import pytest

from server.scene3d import extrude_polygon, quat_wxyz, triangulate
from server.viser_view import ViserView
from tests.server.conftest import AUTH, make_client


def _until(pred: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_scene_follows_the_session_and_stops_with_the_server(tmp_path: Path) -> None:
    with make_client(tmp_path, viser="on", viser_port=0) as client:
        view: ViserView = client.app.state.viser  # type: ignore[attr-defined]
        session = client.app.state.session  # type: ignore[attr-defined]
        assert client.get("/api/session").json()["viser_url"] == "/view3d/"
        url = view.url  # the viser server itself, on loopback
        assert url is not None
        port = urlparse(url).port
        assert url.startswith("http://127.0.0.1:") and port
        with urllib.request.urlopen(url, timeout=5) as page:
            assert page.status == 200 and b"<html" in page.read().lower()

        obstacle_nodes = {f"/obstacles/{o.id}" for o in session.map.obstacles}
        assert obstacle_nodes, "the default map has obstacles"
        assert _until(lambda: obstacle_nodes | {"/robot"} <= view.node_names())
        assert "/obstacles/boundary" in view.node_names()

        (x0, y0, z0), _ = view.robot_pose()
        p = session.backend.pose
        assert math.hypot(x0 - p.x_m, y0 - p.y_m) < 1e-3 and z0 > 0.0

        # Drive: the robot node follows the robot (position and yaw).
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        assert _until(lambda: math.dist(view.robot_pose()[0][:2], (x0, y0)) > 0.3)
        client.post("/api/run/pause", headers=AUTH)
        time.sleep(0.3)  # the view catches up with the paused robot
        (x1, y1, _), (w, _qx, _qy, qz) = view.robot_pose()
        p = session.backend.pose
        assert math.hypot(x1 - p.x_m, y1 - p.y_m) < 1e-3
        assert abs(math.remainder(2.0 * math.atan2(qz, w) - p.heading_rad, math.tau)) < 1e-3

        # A world edit rebuilds the obstacles.
        box = [[1.0, 1.0], [1.4, 1.0], [1.4, 1.4], [1.0, 1.4]]
        r = client.post(
            "/api/world/obstacles", json={"kind": "polygon", "points": box}, headers=AUTH
        )
        new = f"/obstacles/{r.json()['id']}"
        assert _until(lambda: new in view.node_names())
        assert view.frames_shown > 0
    assert view.server is None
    assert not _port_open(port), "the viser server still listens after shutdown"


def test_session_without_3d_reports_no_url(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        assert client.get("/api/session").json()["viser_url"] is None
        assert client.app.state.viser is None  # type: ignore[attr-defined]


def test_concave_polygon_triangulates_inside_and_quaternion_is_unit() -> None:
    # An L-shaped room: a fan from vertex 0 would cover the notch.
    ell = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]
    tris = triangulate(ell)
    assert len(tris) == len(ell) - 2
    area = sum(
        0.5
        * abs(
            (ell[b][0] - ell[a][0]) * (ell[c][1] - ell[a][1])
            - (ell[b][1] - ell[a][1]) * (ell[c][0] - ell[a][0])
        )
        for a, b, c in tris
    )
    assert abs(area - 3.0) < 1e-9  # exactly the L's area: no triangle over the notch
    verts, faces = extrude_polygon(list(reversed(ell)), 0.5)
    assert verts.shape == (12, 3) and faces.shape == (4 + 2 * 6, 3)
    assert float(verts[:, 2].max()) == 0.5
    q = quat_wxyz(0.1, -0.2, 2.0)
    assert abs(math.fsum(c * c for c in q) - 1.0) < 1e-12
    assert quat_wxyz(0.0, 0.0, math.pi / 2)[3] == math.sin(math.pi / 4)


def test_viser_settings_flags_and_environment() -> None:
    from server.settings import SettingsError, load_settings

    assert load_settings({"viser_port": 0}, {}).viser_port == 0  # 0 means any free port
    assert load_settings({}, {}).viser is False  # only `nfnav serve` turns it on by default
    s = load_settings({}, {"NFNAV_VISER": "on", "NFNAV_VISER_PORT": "9001"})
    assert s.viser and s.viser_port == 9001
    for bad in ({"viser": "maybe"}, {"viser_port": 70000}):
        try:
            load_settings(bad, {})
        except SettingsError as exc:
            assert "viser" in str(exc)
        else:
            raise AssertionError(f"{bad} was accepted")


def test_serve_refuses_a_bad_viser_port(capsys: pytest.CaptureFixture[str]) -> None:
    from cli.main import main

    assert main(["serve", "--viser-port", "99999", "--port", "0"]) == 2
    assert "viser_port 99999" in capsys.readouterr().err


def test_the_3d_view_is_served_through_the_console_with_the_token(tmp_path: Path) -> None:
    """viser listens on loopback only; /view3d serves it at the console's address, to other
    machines with the token (kept in a cookie for viser's own websocket)."""
    import viser
    from fastapi.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from tests.server.conftest import TOKEN

    # Bound to the LAN (any Host name), as a console a remote viewer reaches is.
    with make_client(tmp_path, viser="on", viser_port=0, host="0.0.0.0") as client:
        page = client.get("/view3d/")
        assert page.status_code == 200 and b"<html" in page.content.lower()
        protocol = f"viser-v{viser.__version__}"
        with client.websocket_connect("/view3d", subprotocols=[protocol]) as ws:
            first = ws.receive_bytes()  # viser's scene messages, through the bridge
            assert len(first) > 0
        remote = TestClient(client.app, client=("192.0.2.7", 5000))
        refused = remote.get("/view3d/")
        assert refused.status_code == 401 and "token" in refused.text
        with (
            pytest.raises(WebSocketDisconnect) as info,
            remote.websocket_connect("/view3d", subprotocols=[protocol]) as ws,
        ):
            ws.receive_bytes()
        assert info.value.code == 1008
        page = remote.get(f"/view3d/?token={TOKEN}")
        assert page.status_code == 200 and remote.cookies.get("nfnav_token") == TOKEN
        with remote.websocket_connect("/view3d", subprotocols=[protocol]) as ws:  # the cookie
            assert len(ws.receive_bytes()) > 0


def test_no_3d_view_no_proxy(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        assert client.get("/api/session").json()["viser_url"] is None
        r = client.get("/view3d/")
        assert r.status_code == 404 and "--no-3d" in r.text
