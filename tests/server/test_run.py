"""Run control and safety against a real session on the simulator."""

from __future__ import annotations

import time

from fastapi.testclient import TestClient

from tests.server.conftest import AUTH

# A whole run flat out takes seconds on a quiet machine; a loaded one may give this
# process a fraction of a core. What such a test checks is where the run ends, not when.
RUN_DEADLINE_S = 120.0


def wait_for(client: TestClient, pred: object, timeout_s: float = 20.0) -> dict[str, object]:
    assert callable(pred)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        st: dict[str, object] = client.get("/api/state").json()
        if pred(st):
            return st
        time.sleep(0.05)
    raise AssertionError(
        f"condition not met in {timeout_s} s; last state {st['run_state']} at t={st['time_s']} s"
    )


def test_defaults_are_idle_and_stop(client: TestClient) -> None:
    st = client.get("/api/state").json()
    assert st["run_state"] == "idle" and st["mode"] == "stop"
    assert st["pose_est"] is None and st["covariance"] is None


def test_control_needs_the_token(client: TestClient) -> None:
    r = client.post("/api/run/start")
    assert r.status_code == 401 and "token" in r.json()["detail"]
    r = client.post("/api/run/start", headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 401


def test_start_reaches_the_goal(client: TestClient) -> None:
    r = client.post("/api/run/start", headers=AUTH)
    assert r.status_code == 200 and r.json()["mode"] == "auto"
    st = wait_for(client, lambda s: s["run_state"] == "finished", RUN_DEADLINE_S)
    goal, pose = st["goal_xy_m"], st["pose_true"]
    assert isinstance(goal, list) and isinstance(pose, dict)
    gx, gy = goal
    assert ((pose["x_m"] - gx) ** 2 + (pose["y_m"] - gy) ** 2) ** 0.5 < 0.5
    assert st["goal_reached"] is True and st["collisions"] == 0
    traj = client.get("/api/trajectory").json()
    assert len(traj["x_m"]) > 100 and traj["time_s"] == sorted(traj["time_s"])


def test_pause_and_single_step(client: TestClient) -> None:
    client.post("/api/run/start", headers=AUTH)
    client.post("/api/run/pause", headers=AUTH)
    t0 = client.get("/api/run").json()["time_s"]
    time.sleep(0.1)
    assert client.get("/api/run").json()["time_s"] == t0  # paused: time stands still
    r = client.post("/api/run/step", headers=AUTH)
    assert abs(r.json()["time_s"] - (t0 + 0.1)) < 1e-9
    client.post("/api/run/start", headers=AUTH)
    r = client.post("/api/run/step", headers=AUTH)
    assert r.status_code == 409 and "pause" in r.json()["detail"]


def test_stop_from_any_client_wins(client: TestClient) -> None:
    # At speed max a whole run can end between two polls: watch it at 4x real time.
    assert client.put("/api/run/speed", json={"speed": "4"}, headers=AUTH).status_code == 200
    client.post("/api/run/start", headers=AUTH)
    wait_for(client, lambda s: s["speed_mps"] > 0.2)
    r = client.post("/api/run/stop")  # no token, no lease
    assert r.status_code == 200 and r.json()["mode"] == "stop"
    st = wait_for(client, lambda s: abs(s["speed_mps"]) < 1e-3, timeout_s=5.0)
    assert st["command"] == {"speed_mps": 0.0, "turn_rate_radps": 0.0, "steering_rad": None}


def test_estop_pauses_and_reset_returns_to_start(client: TestClient) -> None:
    start = client.get("/api/state").json()["pose_true"]
    client.post("/api/run/start", headers=AUTH)
    wait_for(client, lambda s: s["time_s"] > 2.0)
    r = client.post("/api/run/estop")
    assert r.json()["run_state"] == "paused" and r.json()["mode"] == "stop"
    r = client.post("/api/run/reset", headers=AUTH)
    assert r.json()["run_state"] == "idle" and r.json()["time_s"] == 0.0
    assert client.get("/api/state").json()["pose_true"] == start
    assert client.get("/api/trajectory").json()["x_m"] == []


def test_speed_change_is_validated(client: TestClient) -> None:
    r = client.put("/api/run/speed", json={"speed": "4"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["speed"] == "4"
    r = client.put("/api/run/speed", json={"speed": "zero"}, headers=AUTH)
    assert r.status_code == 422 and "max" in r.json()["detail"]


def test_real_time_pacing(tmp_path: object) -> None:
    from pathlib import Path

    from tests.server.conftest import make_client

    assert isinstance(tmp_path, Path)
    with make_client(tmp_path, speed="4") as c:
        t_before_start = time.perf_counter()
        c.post("/api/run/start", headers=AUTH)
        t_after_start = time.perf_counter()
        time.sleep(0.5)
        t_before_pause = time.perf_counter()
        sim_s = c.post("/api/run/pause", headers=AUTH).json()["time_s"]
        t_after_pause = time.perf_counter()
    # 4x real time: the loop runs from inside the start request until inside the pause
    # request, so the simulated time lies within 4x the windows around those calls (the
    # lower side coarse, 0.5x, for a shared CPU; the upper side one control period over).
    assert 0.5 * 4.0 * (t_before_pause - t_after_start) <= sim_s
    assert sim_s <= 4.0 * (t_after_pause - t_before_start) + 0.1 + 1e-9


def test_a_finished_run_leaves_the_robot_at_rest(client: TestClient) -> None:
    client.put("/api/run/speed", json={"speed": "max"}, headers=AUTH)
    client.post("/api/run/start", headers=AUTH)
    st = wait_for(client, lambda s: s["run_state"] == "finished", timeout_s=60.0)
    assert abs(st["speed_mps"]) < 1e-3


def test_a_failing_navigator_stops_the_robot_and_the_loop_lives(client: TestClient) -> None:
    """Fault injection: the real BBFH, made to fail after a few steps with an error it
    does not guard against. The session stops, says why, and keeps serving."""
    from core.nav.bbfh import BBFHNavigator
    from core.types import Command, Observation

    class FailingBBFH(BBFHNavigator):
        steps = 0

        def step(self, observation: Observation) -> Command:
            self.steps += 1
            if self.steps > 5:
                raise RuntimeError("sensor driver crashed")
            return super().step(observation)

    session = client.app.state.session  # type: ignore[attr-defined]
    session.install_navigator(FailingBBFH(session.robot))
    assert client.post("/api/run/start", headers=AUTH).status_code == 200
    st = wait_for(client, lambda s: s["run_state"] == "paused", 5.0)
    assert st["mode"] == "stop" and "sensor driver crashed" in st["stop_reason"]
    time.sleep(0.3)
    assert client.get("/api/state").json()["pose_true"] == st["pose_true"]  # nothing moves
    # The loop task survived: the session still answers and still runs when asked.
    session.install_navigator(BBFHNavigator(session.robot))
    assert client.post("/api/run/start", headers=AUTH).status_code == 200
    # (At speed max the run may already have finished by the first poll.)
    wait_for(
        client,
        lambda s: s["run_state"] in ("running", "finished") and s["time_s"] > st["time_s"],
        5.0,
    )
