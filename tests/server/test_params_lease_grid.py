"""Parameters, the control lease, grid and session info."""

from __future__ import annotations

import numpy as np
from fastapi.testclient import TestClient

from tests.server.conftest import AUTH, TOKEN
from tests.server.test_run import wait_for

OTHER = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "other"}


def test_params_are_validated_and_versioned(client: TestClient) -> None:
    p = client.get("/api/params").json()
    assert p["sim_noise"] == "none" and "goal_tolerance_m" in p["nav"]
    body = {"version": p["version"], "sim_noise": "mult:0.1", "nav": {"goal_tolerance_m": 0.4}}
    r = client.put("/api/params", json=body, headers=AUTH)
    assert r.status_code == 200
    assert r.json()["version"] == p["version"] + 1 and r.json()["nav"]["goal_tolerance_m"] == 0.4
    session = client.app.state.session  # type: ignore[attr-defined]
    assert session.backend.sim.config.noise.kind == "multiplicative"
    assert session.local_navigator.params.goal_tolerance_m == 0.4
    r = client.put("/api/params", json=body, headers=AUTH)  # stale version
    assert r.status_code == 409 and "GET /api/params" in r.json()["detail"]
    v = r2 = client.get("/api/params").json()["version"]
    for bad, word in (
        ({"sim_noise": "loud"}, "noise"),
        ({"nav": {"nope": 1}}, "unknown"),
        ({"nav": {"goal_tolerance_m": -1}}, ">= 0"),
        ({"nav": {"arbiter_decision": "vote"}}, "argmax"),
    ):
        r2 = client.put("/api/params", json={"version": v, **bad}, headers=AUTH)
        assert r2.status_code == 422 and word in r2.json()["detail"], r2.text


def test_lease_take_over_and_notice(client: TestClient) -> None:
    r = client.post("/api/lease", json={"name": "Ana"}, headers=AUTH)
    assert r.json()["you_hold_it"] is True
    r = client.post("/api/run/start", headers=OTHER)
    assert r.status_code == 409 and "takeover" in r.json()["detail"]
    assert client.post("/api/lease", json={"name": "Bo"}, headers=OTHER).status_code == 409
    r = client.post("/api/lease/takeover", json={"name": "Bo"}, headers=OTHER)
    assert r.json()["holder"] == "other" and "Ana" in r.json()["notice"]
    st = client.get("/api/state").json()
    assert st["lease"]["holder_name"] == "Bo" and "taken over" in st["lease"]["notice"]
    assert client.post("/api/run/start", headers=AUTH).status_code == 409
    assert client.post("/api/run/stop").status_code == 200  # stop needs no lease
    assert client.delete("/api/lease", headers=OTHER).json()["holder"] is None
    assert client.post("/api/run/start", headers=AUTH).status_code == 200


def test_grid_is_binary_with_shape_and_dtype(client: TestClient) -> None:
    client.post("/api/run/start", headers=AUTH)
    wait_for(client, lambda s: s["time_s"] > 3.0)
    r = client.get("/api/grid")
    assert r.headers["content-type"] == "application/octet-stream"
    rows, cols = (int(v) for v in r.headers["x-grid-shape"].split(","))
    assert r.headers["x-grid-dtype"] == "uint8"
    cells = np.frombuffer(r.content, dtype=np.uint8).reshape(rows, cols)
    assert cells.max() >= 1 and cells.max() <= float(r.headers["x-grid-limit"])


def test_session_info_and_openapi(client: TestClient) -> None:
    info = client.get("/api/session").json()
    assert info["backend"] == "sim" and info["protocol"] == "nfnav.v1"
    assert info["connected"] is True and "nfnav" in info["versions"]
    spec = client.get("/openapi.json").json()
    assert "/api/run/start" in spec["paths"] and "/api/grid" in spec["paths"]
    assert client.get("/docs").status_code == 200


def test_remote_viewer_needs_the_token(tmp_path: object) -> None:
    from pathlib import Path

    from fastapi.testclient import TestClient as TC

    from server.app import create_app
    from server.settings import load_settings

    assert isinstance(tmp_path, Path)
    flags = {"token": TOKEN, "maps_dir": str(tmp_path), "host": "0.0.0.0"}  # on the LAN
    app = create_app(load_settings(flags, {}))
    with TC(app, client=("192.0.2.7", 5000)) as remote:
        r = remote.get("/api/state")
        assert r.status_code == 401 and "token" in r.json()["detail"]
        assert remote.get("/api/state", headers=AUTH).status_code == 200
