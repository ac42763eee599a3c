"""The websocket: subprotocol, snapshot then deltas, binary grid, rate, newest state."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.grid_codec import GridFrame, decode_frame
from tests.server.conftest import AUTH, make_client


def receive(ws: Any) -> dict[str, Any] | bytes:
    msg = ws.receive()
    if msg.get("bytes") is not None:
        return bytes(msg["bytes"])
    if msg.get("text") is None:
        raise WebSocketDisconnect(msg.get("code", 1000))
    out: dict[str, Any] = json.loads(msg["text"])
    return out


def test_subprotocol_is_required(client: TestClient) -> None:
    with pytest.raises(WebSocketDisconnect) as info, client.websocket_connect("/ws") as ws:
        ws.receive_text()
    assert info.value.code == 1002


def test_snapshot_then_deltas_and_grid(tmp_path: Path) -> None:
    with make_client(tmp_path, speed="2") as client:
        _snapshot_then_deltas(client)


def _snapshot_then_deltas(client: TestClient) -> None:
    with client.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws:
        assert ws.accepted_subprotocol == "nfnav.v1"
        snap = receive(ws)
        assert isinstance(snap, dict) and snap["type"] == "snapshot"
        assert snap["protocol"] == "nfnav.v1" and snap["state"]["mode"] == "stop"
        assert snap["world"]["map"]["name"] == "cluttered"
        state = dict(snap["state"])
        full = receive(ws)
        assert isinstance(full, bytes)
        grid: GridFrame | None = decode_frame(full, None)
        assert grid is not None and grid.cells.shape == (401, 401)
        client.post("/api/run/start", headers=AUTH)
        deltas, grid_frames = 0, 0
        while deltas < 5:
            msg = receive(ws)
            if isinstance(msg, bytes):
                grid = decode_frame(msg, grid)
                grid_frames += 1
                continue
            if msg["type"] == "delta":
                deltas += 1
                assert "stamp_unix_s" in msg and "seq" in msg["changes"]
                assert "controller" not in msg["changes"]  # unchanged keys are not resent
                state.update(msg["changes"])
        assert deltas >= 3 and grid_frames >= 1
        assert state["run_state"] == "running" and state["mode"] == "auto"
        assert set(state["explain"]["forces"]) >= {"north", "west", "east"}
        client.post("/api/run/pause", headers=AUTH)
        rest = client.get("/api/state").json()
        # Drain to the paused state: the client's picture converges on the server's.
        deadline = time.monotonic() + 3.0
        while state["seq"] != rest["seq"] and time.monotonic() < deadline:
            msg = receive(ws)
            if isinstance(msg, bytes):
                grid = decode_frame(msg, grid)
            elif msg["type"] == "delta":
                state.update(msg["changes"])
        assert state["pose_true"] == rest["pose_true"] and state["run_state"] == "paused"
        served = np.frombuffer(client.get("/api/grid").content, dtype=np.uint8)
        assert grid is not None and np.array_equal(grid.cells.ravel(), served)


def test_world_edit_is_pushed(client: TestClient) -> None:
    with client.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws:
        receive(ws)
        client.post(
            "/api/world/obstacles",
            json={"kind": "circle", "points": [[4.0, 4.0]], "radius_m": 0.3},
            headers=AUTH,
        )
        for _ in range(20):
            msg = receive(ws)
            if isinstance(msg, dict) and msg["type"] == "world":
                assert any(o.get("radius_m") == 0.3 for o in msg["map"]["obstacles"])
                return
        raise AssertionError("no world message after an edit")


def test_rate_is_capped_and_a_slow_client_gets_the_newest_state(client: TestClient) -> None:
    # Teleop keeps the loop cycling (no goal to finish at); speed max: thousands of cycles/s.
    client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH)
    client.post("/api/teleop", json={"speed_mps": 0.0, "turn_rate_radps": 0.1}, headers=AUTH)
    with client.websocket_connect("/ws?rate_hz=10", subprotocols=["nfnav.v1"]) as ws:
        receive(ws)
        t0, n = time.monotonic(), 0
        while time.monotonic() - t0 < 1.0:
            msg = receive(ws)
            if isinstance(msg, dict) and msg["type"] == "delta":
                n += 1
        # The cap: about 10 deltas a second, not one per cycle (thousands). How many fewer
        # arrive depends on the machine's load (other tests share the cores), so the
        # lower bound only checks that deltas flow.
        assert 2 <= n <= 13
        time.sleep(0.5)  # do not read: the server must not queue
        server_seq = client.get("/api/state").json()["seq"]
        for _ in range(10):
            msg = receive(ws)
            if isinstance(msg, dict) and msg["type"] == "delta":
                # The next delta is at most a fraction of a second old, not 0.5 s of backlog.
                assert msg["seq"] >= server_seq - 5000
                break


def test_ping_pong(client: TestClient) -> None:
    with client.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws:
        receive(ws)
        ws.send_text(json.dumps({"type": "ping", "t": 42}))
        for _ in range(10):
            msg = receive(ws)
            if isinstance(msg, dict) and msg["type"] == "pong":
                assert msg["t"] == 42
                return
        raise AssertionError("no pong")


def _ages_of_a_slow_reader(client: TestClient, acknowledge: bool) -> list[int]:
    """Read one delta a second (the loop runs at 10 Hz) and say how many states old each
    was when read."""
    with client.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws:
        snap = json.loads(ws.receive_text())
        if acknowledge:
            ws.send_text(json.dumps({"type": "ack", "seq": snap["state"]["seq"]}))
        ages = []
        for _ in range(4):
            time.sleep(1.0)  # the slow reader dawdles for ten cycles
            while True:
                msg = ws.receive()
                if msg.get("text") is None:
                    continue  # a grid frame
                data = json.loads(msg["text"])
                if data["type"] == "delta":
                    break
            ages.append(client.get("/api/state").json()["seq"] - data["seq"])
            if acknowledge:
                ws.send_text(json.dumps({"type": "ack", "seq": data["seq"]}))
        return ages


def test_a_slow_reader_that_acknowledges_gets_no_growing_backlog(tmp_path: Path) -> None:
    """Without acks each delta a slow reader reads is older than the one before (a backlog
    builds up in the socket); with acks at most ACK_WINDOW deltas wait for it, so the age
    stays bounded at about ACK_WINDOW reads."""
    from server.ws import ACK_WINDOW, acknowledged_seq

    assert acknowledged_seq('{"type": "ack", "seq": 7}') == 7
    assert acknowledged_seq('{"type": "ack", "seq": -1}') is None
    assert acknowledged_seq('{"type": "ack", "seq": true}') is None
    assert acknowledged_seq('{"type": "ping"}') is None
    assert acknowledged_seq(b'{"type": "ack", "seq": 1}') is None
    with make_client(tmp_path, speed="1") as client:
        client.post("/api/lease", json={"name": "t"}, headers=AUTH)
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        backlog = _ages_of_a_slow_reader(client, acknowledge=False)
        bounded = _ages_of_a_slow_reader(client, acknowledge=True)
    per_read = 10  # states the loop publishes while the reader dawdles
    assert backlog[-1] > (ACK_WINDOW + 1) * per_read, backlog  # it keeps growing
    assert bounded[-1] <= (ACK_WINDOW + 0.5) * per_read, bounded
    assert bounded[-1] - bounded[1] <= per_read // 2, bounded  # and stops growing
