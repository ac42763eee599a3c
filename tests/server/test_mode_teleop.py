"""Modes, behaviour locks, teleop and its deadman, controller choice."""

from __future__ import annotations

import time
from typing import Any

from fastapi.testclient import TestClient

from tests.server.conftest import AUTH
from tests.server.test_run import wait_for


def test_modes_offered_and_locks_refused_clearly(client: TestClient) -> None:
    r = client.get("/api/mode").json()
    assert r["mode"] == "stop" and {"stop", "auto", "teleop"} <= set(r["modes"])
    # BBFH runs any one behaviour alone ...
    r = client.put("/api/mode", json={"mode": "lock:wall_following_left"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["mode"] == "lock:wall_following_left"
    assert client.put("/api/mode", json={"mode": "stop"}, headers=AUTH).status_code == 200
    # ... a controller without behaviours refuses with a message saying what to use.
    r = client.put("/api/controller", json={"name": "vfh"}, headers=AUTH)
    assert r.status_code == 200
    r = client.put("/api/mode", json={"mode": "lock:wall_following_left"}, headers=AUTH)
    assert r.status_code == 409
    assert "cannot lock" in r.json()["detail"] and "auto" in r.json()["detail"]
    r = client.put("/api/mode", json={"mode": "lock:dance"}, headers=AUTH)
    assert r.status_code == 422 and "wall_following_left" in r.json()["detail"]
    r = client.put("/api/mode", json={"mode": "fly"}, headers=AUTH)
    assert r.status_code == 422 and "teleop" in r.json()["detail"]


def test_teleop_needs_teleop_mode(client: TestClient) -> None:
    r = client.post("/api/teleop", json={"speed_mps": 0.3, "turn_rate_radps": 0.0}, headers=AUTH)
    assert r.status_code == 409 and "switch to teleop" in r.json()["detail"]


def test_teleop_drives_and_the_deadman_stops(client: TestClient) -> None:
    assert client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH).status_code == 200
    x0 = client.get("/api/state").json()["pose_true"]["x_m"]
    body = {"speed_mps": 0.4, "turn_rate_radps": 0.0}
    # A held key: commands at 10 Hz until the loop has sent one (a loaded machine may take
    # several periods to run the next cycle; the deadman is not what is tested here).
    deadline = time.monotonic() + 20.0
    while True:
        r = client.post("/api/teleop", json=body, headers=AUTH)
        assert r.status_code == 200 and r.json()["deadman_s"] == 0.5
        moving = client.get("/api/state").json()
        if moving["command"]["speed_mps"] == 0.4 or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert moving["command"]["speed_mps"] == 0.4 and moving["mode"] == "teleop"
    # Released: no command for more than 500 ms -> the loop sends stop.
    st: dict[str, Any] = wait_for(client, lambda s: s["command"]["speed_mps"] == 0.0, timeout_s=2.0)
    assert st["pose_true"]["x_m"] != x0
    time.sleep(0.3)
    still = client.get("/api/state").json()
    assert abs(still["speed_mps"]) < 1e-3 and still["mode"] == "teleop"


def test_teleop_is_clamped_to_the_robot(client: TestClient) -> None:
    client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH)
    r = client.post("/api/teleop", json={"speed_mps": 4.0, "turn_rate_radps": -9.0}, headers=AUTH)
    speed, turn = r.json()["speed_mps"], r.json()["turn_rate_radps"]
    assert 0.0 < speed < 4.0 and -9.0 < turn < 0.0
    r = client.post("/api/teleop", json={"speed_mps": 40.0, "turn_rate_radps": 0}, headers=AUTH)
    assert r.status_code == 422  # outside the schema's range


def test_controller_choice(client: TestClient) -> None:
    r = client.get("/api/controller").json()
    assert "bbfh" in r["available"] and r["name"] == "bbfh"
    for name in r["available"]:
        assert (
            client.put("/api/controller", json={"name": name}, headers=AUTH).json()["name"] == name
        )
    assert client.get("/api/state").json()["controller"] == r["available"][-1]
    r = client.put("/api/controller", json={"name": "magic"}, headers=AUTH)
    assert r.status_code == 422 and "bbfh" in r.json()["detail"]
