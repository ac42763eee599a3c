"""Run summaries and the run history (server.store) against a real session on the simulator:
the summary when a run ends, GET /api/runs and its filters, run again, a restart."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from server.store import SERIES_POINTS, RunList, RunRecord
from tests.server.conftest import AUTH, make_client
from tests.server.test_run import RUN_DEADLINE_S, wait_for


def _finished_run(client: TestClient) -> dict[str, Any]:
    assert client.post("/api/run/start", headers=AUTH).status_code == 200
    st = wait_for(client, lambda s: s["run_state"] == "finished", RUN_DEADLINE_S)
    last = st["last_run"]
    assert isinstance(last, dict)
    return last


def _stored(client: TestClient, total: int, **query: str) -> dict[str, Any]:
    """GET /api/runs once the writer has stored ``total`` runs."""
    deadline = time.monotonic() + 10.0
    while True:
        r = client.get("/api/runs", params=query)
        assert r.status_code == 200, r.text
        body: dict[str, Any] = r.json()
        if body["total"] >= total or time.monotonic() > deadline:
            assert body["total"] == total, body["total"]
            RunList.model_validate(body)
            return body
        time.sleep(0.05)


def test_a_reached_run_is_summarised_and_stored(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        assert client.get("/api/state").json()["last_run"] is None
        assert client.get("/api/runs").json() == {"runs": [], "total": 0}
        run = _finished_run(client)
        RunRecord.model_validate(run)
        assert run["result"] == "reached" and run["reason"] == "goal reached"
        assert run["map"] == "cluttered" and run["robot"] and run["controller"] == "bbfh"
        assert run["planner"] == client.get("/api/state").json()["planner"]
        start, goal = run["start"], run["goal"]
        straight_m = math.hypot(goal["x_m"] - start["x_m"], goal["y_m"] - start["y_m"])
        assert run["path_length_m"] > 0.9 * straight_m > 0
        assert run["time_s"] > 0 and run["collisions"] == 0 and run["escapes"] >= 0
        assert run["started_utc"] < run["ended_utc"] and run["ended_utc"].endswith("Z")
        assert run["params_version"] == client.get("/api/params").json()["version"]
        assert run["recording"] is None  # nothing was recorded
        series = run["series"]
        n = len(series["t_s"])
        assert 2 <= n <= SERIES_POINTS
        assert all(len(series[k]) == n for k in ("speed_mps", "x_m", "y_m"))
        assert series["t_s"] == sorted(series["t_s"]) and series["t_s"][-1] == run["time_s"]
        assert (series["x_m"][0], series["y_m"][0]) == (
            round(start["x_m"], 3),
            round(start["y_m"], 3),
        )
        assert max(series["speed_mps"]) > 0.1
        body = _stored(client, 1)
        assert body["runs"] == [run]
        assert client.get(f"/api/runs/{run['id']}").json() == run
        session = client.app.state.session  # type: ignore[attr-defined]
        params = session.datastore.run_params(run["id"])
        assert params is not None and params["version"] == run["params_version"]


def _from(a: dict[str, float], b: dict[str, float]) -> float:
    return math.hypot(a["x_m"] - b["x_m"], a["y_m"] - b["y_m"])


def test_stop_reset_and_filters(tmp_path: Path) -> None:
    with make_client(tmp_path, speed="4") as client:
        start = client.get("/api/state").json()["pose_true"]
        client.post("/api/run/start", headers=AUTH)
        # Off the start for sure (the summary names the start within 5 cm of it): after a
        # fixed 0.5 s the robot could still be accelerating inside that circle.
        wait_for(client, lambda s: _from(start, s["pose_true"]) > 0.2 and s["time_s"] > 0.5)
        client.post("/api/run/stop")  # anyone may stop: the run ends there
        st = wait_for(client, lambda s: s["last_run"] is not None)
        stopped = st["last_run"]
        assert stopped["result"] == "stopped" and stopped["reason"] == "stopped by the operator"
        assert stopped["goal"] is not None and stopped["time_s"] > 0.4
        client.post("/api/run/start", headers=AUTH)  # motion again: a second run
        wait_for(client, lambda s: s["time_s"] > stopped["time_s"] + 0.5)
        client.post("/api/run/reset", headers=AUTH)
        reset = client.get("/api/state").json()["last_run"]
        assert reset["result"] == "reset" and reset["id"] == stopped["id"] + 1
        assert reset["start"]["name"] == ""  # it began where the first one stopped
        all_runs = _stored(client, 2)
        assert [r["result"] for r in all_runs["runs"]] == ["reset", "stopped"]
        assert _stored(client, 1, result="stopped")["runs"] == [stopped]
        assert _stored(client, 0, controller="vfh")["runs"] == []
        assert _stored(client, 0, map="corridor")["runs"] == []
        day = stopped["started_utc"][:10]
        assert _stored(client, 2, since=day, until=day)["total"] == 2
        assert _stored(client, 0, until=day + "T00:00:00Z")["total"] == 0
        assert _stored(client, 2, limit="1", offset="1")["runs"] == [stopped]
        bad = client.get("/api/runs", params={"since": "yesterday"})
        assert bad.status_code == 422 and "since 'yesterday'" in bad.json()["detail"]
        assert client.get("/api/runs", params={"result": "won"}).status_code == 422
        missing = client.get("/api/runs/999")
        assert missing.status_code == 404 and "GET /api/runs" in missing.json()["detail"]


def test_a_stop_on_a_collision_is_a_collision(tmp_path: Path) -> None:
    with make_client(tmp_path, speed="4") as client:
        client.post("/api/run/start", headers=AUTH)
        wait_for(client, lambda s: s["time_s"] > 0.3)
        session = client.app.state.session  # type: ignore[attr-defined]
        session.stop("bumper: collision at the front")  # as a collision stop would
        run = client.get("/api/state").json()["last_run"]
        assert run["result"] == "collision" and run["reason"] == "bumper: collision at the front"


def test_run_again(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        first = _finished_run(client)
        _stored(client, 1)
        path = f"/api/runs/{first['id']}/again"
        assert client.post(path).status_code == 401  # control: the token
        assert client.post("/api/runs/999/again", headers=AUTH).status_code == 404
        # Elsewhere first: another controller and start, then run the first one again.
        client.put("/api/controller", json={"name": "vfh"}, headers=AUTH)
        r = client.post(path, headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.json()["id"] == first["id"]
        st = client.get("/api/state").json()
        assert st["controller"] == "bbfh" and st["run_state"] in ("running", "finished")
        if st["run_state"] == "running":
            busy = client.post(path, headers=AUTH)
            assert busy.status_code == 409 and "a run is going" in busy.json()["detail"]
        st = wait_for(client, lambda s: s["run_state"] == "finished", RUN_DEADLINE_S)
        second = st["last_run"]
        assert second["id"] == first["id"] + 1 and second["result"] == "reached"
        for key in ("map", "controller", "planner", "goal"):
            assert second[key] == first[key], key
        assert second["start"]["x_m"] == first["start"]["x_m"]
        assert _stored(client, 2)["runs"][0] == second


def test_run_again_refuses_what_it_cannot_redo(tmp_path: Path) -> None:
    with make_client(tmp_path, speed="4") as client:
        client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH)
        client.post("/api/teleop", json={"speed_mps": 0.2, "turn_rate_radps": 0.0}, headers=AUTH)
        wait_for(client, lambda s: s["time_s"] > 0.3)
        client.post("/api/run/reset", headers=AUTH)
        run = client.get("/api/state").json()["last_run"]
        assert run["result"] == "reset"
        session = client.app.state.session  # type: ignore[attr-defined]
        session.datastore.flush()
        # Stored with a map that no store has: refused with the way out.
        gone = dict(run, id=session.datastore.allocate_run_id(), map="nowhere")
        session.datastore.save_run(gone)
        session.datastore.flush()
        r = client.post(f"/api/runs/{gone['id']}/again", headers=AUTH)
        assert r.status_code == 409 and "neither built in nor saved" in r.json()["detail"]
        without_goal = dict(run, id=session.datastore.allocate_run_id(), goal=None)
        session.datastore.save_run(without_goal)
        session.datastore.flush()
        r = client.post(f"/api/runs/{without_goal['id']}/again", headers=AUTH)
        assert r.status_code == 409 and "no goal" in r.json()["detail"]


def test_the_history_survives_a_restart(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with make_client(tmp_path / "maps", data_dir=str(data)) as a:
        run = _finished_run(a)
        edit = {"version": a.get("/api/params").json()["version"], "nav": {"goal_tolerance_m": 0.4}}
        assert a.put("/api/params", json=edit, headers=AUTH).status_code == 200
    with make_client(tmp_path / "maps", data_dir=str(data)) as b:
        body = _stored(b, 1)
        assert body["runs"] == [run]
        assert b.get("/api/state").json()["last_run"] is None  # the history, not the state
        versions = [v for v, _saved, _p in b.app.state.session.datastore.params_versions()]  # type: ignore[attr-defined]
        assert versions == [run["params_version"], run["params_version"] + 1]
        second = _finished_run(b)
        assert second["id"] == run["id"] + 1
        assert second["params_version"] == run["params_version"] + 1
