"""Live map edits and the map store."""

from __future__ import annotations

import io
from pathlib import Path

from fastapi.testclient import TestClient
from PIL import Image

from tests.server.conftest import AUTH

BOX = [[3.0, 3.0], [3.6, 3.0], [3.6, 3.6], [3.0, 3.6]]


def test_add_move_delete_obstacle_reaches_the_simulator(client: TestClient) -> None:
    app = client.app
    session = app.state.session  # type: ignore[attr-defined]
    n0 = len(session.backend.sim.world_map.obstacles)
    r = client.post("/api/world/obstacles", json={"kind": "polygon", "points": BOX}, headers=AUTH)
    assert r.status_code == 201
    oid = r.json()["id"]
    assert len(session.backend.sim.world_map.obstacles) == n0 + 1
    r = client.post(f"/api/world/obstacles/{oid}/move", json={"dx_m": 1.0, "dy_m": 0}, headers=AUTH)
    assert r.json()["points"][0] == [4.0, 3.0]
    moved = next(o for o in session.backend.sim.world_map.obstacles if o.id == oid)
    assert moved.points[0] == (4.0, 3.0)
    assert client.delete(f"/api/world/obstacles/{oid}", headers=AUTH).status_code == 200
    assert len(session.backend.sim.world_map.obstacles) == n0
    r = client.delete(f"/api/world/obstacles/{oid}", headers=AUTH)
    assert r.status_code == 404 and "GET /api/world" in r.json()["detail"]


def test_bad_obstacle_is_refused_with_the_reason(client: TestClient) -> None:
    r = client.post(
        "/api/world/obstacles",
        json={"kind": "polygon", "points": [[1, 1], [2, 2]]},
        headers=AUTH,
    )
    assert r.status_code == 422 and "polygon" in r.json()["detail"]


def test_goal_and_start_edits(client: TestClient) -> None:
    r = client.put("/api/world/goal", json={"x_m": 2.0, "y_m": 8.0}, headers=AUTH)
    assert r.status_code == 200
    st = client.get("/api/state").json()
    assert st["goal_xy_m"] == [2.0, 8.0]
    r = client.put(
        "/api/world/start", json={"x_m": 1.5, "y_m": 1.5, "heading_rad": 0.5}, headers=AUTH
    )
    assert r.json()["applies"] == "now"
    pose = client.get("/api/state").json()["pose_true"]
    assert abs(pose["x_m"] - 1.5) < 1e-6 and abs(pose["heading_rad"] - 0.5) < 1e-6
    r = client.put("/api/world/goal", json={"x_m": 999.0, "y_m": 0.0}, headers=AUTH)
    assert r.status_code == 422 and "outside" in r.json()["detail"]
    r = client.post(
        "/api/world/access_points", json={"name": "ap1", "x_m": 1, "y_m": 1}, headers=AUTH
    )
    world = client.get("/api/world").json()
    assert r.status_code == 201 and world["map"]["access_points"][-1]["name"] == "ap1"


def test_map_store_crud(client: TestClient, tmp_path: Path) -> None:
    listing = client.get("/api/maps").json()
    names = {m["name"] for m in listing["maps"]}
    assert {"cluttered", "u_trap"} <= names and listing["current"] == "cluttered"
    doc = client.get("/api/maps/u_trap").json()
    doc["name"] = "mine"
    assert client.post("/api/maps/mine", json=doc, headers=AUTH).status_code == 201
    assert (tmp_path / "mine.json").is_file()
    r = client.post("/api/maps/mine", json=doc, headers=AUTH)
    assert r.status_code == 409 and "PUT" in r.json()["detail"]
    doc["description"] = "edited"
    assert client.put("/api/maps/mine", json=doc, headers=AUTH).status_code == 200
    assert client.get("/api/maps/mine").json()["description"] == "edited"
    exported = client.get("/api/maps/mine/export")
    assert exported.headers["content-disposition"].endswith('mine.json"')
    assert '"description": "edited"' in exported.text
    assert client.delete("/api/maps/mine", headers=AUTH).status_code == 200
    assert client.get("/api/maps/mine").status_code == 404
    r = client.delete("/api/maps/cluttered", headers=AUTH)
    assert r.status_code == 409 and "built in" in r.json()["detail"]
    r = client.put("/api/maps/bad", json={"name": "bad"}, headers=AUTH)
    assert r.status_code == 422


def test_import_bitmap_and_load_it_live(client: TestClient) -> None:
    img = Image.new("L", (40, 40), 255)
    for x in range(10, 30):
        img.putpixel((x, 20), 0)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    r = client.post(
        "/api/maps/drawn/import?format=.png&size_m=8x8",
        content=buf.getvalue(),
        headers={**AUTH, "Content-Type": "application/octet-stream"},
    )
    assert r.status_code == 201, r.text
    r = client.post("/api/maps/drawn/load", headers=AUTH)
    assert r.status_code == 200
    st = client.get("/api/state").json()
    assert client.get("/api/session").json()["map"] == "drawn" and st["run_state"] == "idle"
    r = client.post("/api/maps/x/import?format=.docx", content=b"abc", headers=AUTH)
    assert r.status_code == 422 and ".png" in r.json()["detail"]
