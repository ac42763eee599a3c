"""The client against a live ``nfnav serve`` (simulator, --speed max): every call, and the
server's errors as exceptions carrying its detail."""

from __future__ import annotations

import json
import math
import re
import socket
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import pytest

from client import (
    ApiError,
    AuthError,
    Client,
    ConflictError,
    InvalidInputError,
    NotFoundError,
    RunTimeoutError,
    ServerUnreachableError,
    TelemetryTimeoutError,
)
from client.models import StateOut
from tests.client.live_server import LiveServer

# Cluttered's first start is (-7.5, -7.5) heading 45 deg, the yard clear around it.
NEAR_GOAL_XY_M = (-6.5, -6.5)
FAR_GOAL_XY_M = (7.5, 7.5)


def open_yard(nav: Client, name: str) -> dict[str, Any]:
    """The cluttered yard without its obstacles, renamed."""
    doc = nav.get_map("cluttered")
    return {**doc, "name": name, "obstacles": [], "description": "an empty yard"}


# -- session, state, reads ------------------------------------------------------------------
def test_session_state_grid_and_trajectory(nav: Client, server: LiveServer) -> None:
    info = nav.wait_until_ready(timeout_s=10.0)
    assert info.backend == "sim" and info.map == "cluttered" and info.speed == "max"
    assert info.protocol == "nfnav.v1"
    state = nav.get_state()
    assert state.run_state == "idle" and state.mode == "stop"
    assert math.isclose(state.pose_true.x_m, -7.5, abs_tol=1e-6)
    grid = nav.get_grid()
    assert grid.dtype == "uint8" and len(grid.cells) == grid.shape[0] * grid.shape[1]
    assert 0 <= grid.cell(0, 0) <= grid.limit
    nav.step_run()
    nav.step_run()
    traj = nav.get_trajectory()
    assert len(traj.time_s) == len(traj.x_m) == 2
    # The URL printed by nfnav serve gives the token too.
    with Client(f"{server.url}/?token={server.token}") as from_console_url:
        assert from_console_url.token == server.token
        assert from_console_url.get_run().run_state == "paused"


# -- maps -----------------------------------------------------------------------------------
def test_map_store_round_trip(nav: Client, tmp_path: Path) -> None:
    listing = nav.list_maps()
    names = {m.name: m for m in listing.maps}
    assert listing.current == "cluttered" and names["cluttered"].builtin
    assert nav.create_map("yard_a", open_yard(nav, "yard_a")).message == "map 'yard_a' created"
    with pytest.raises(ConflictError) as info:
        nav.create_map("yard_a", open_yard(nav, "yard_a"))
    assert info.value.status_code == 409
    assert info.value.detail == "map 'yard_a' exists: replace it with PUT /api/maps/yard_a"
    doc = open_yard(nav, "yard_a")
    doc["description"] = "replaced"
    nav.replace_map("yard_a", doc)
    assert nav.get_map("yard_a")["description"] == "replaced"
    assert json.loads(nav.export_map("yard_a"))["name"] == "yard_a"
    # A file upload: from a path (the suffix gives the format) and as bytes.
    path = tmp_path / "yard_b.json"
    path.write_text(json.dumps(open_yard(nav, "yard_b")))
    assert "imported with 0 obstacles" in nav.import_map_file("yard_b", path).message
    raw = json.dumps(open_yard(nav, "yard_c")).encode()
    nav.import_map_file("yard_c", raw, format=".json")
    listed = {m.name: m for m in nav.list_maps().maps}
    assert {"yard_a", "yard_b", "yard_c"} <= set(listed) and not listed["yard_a"].builtin
    nav.load_map("yard_b")
    assert nav.get_world().map["name"] == "yard_b" and nav.get_session().map == "yard_b"
    nav.save_current_map("yard_d")
    assert nav.get_map("yard_d")["obstacles"] == []
    for name in ("yard_a", "yard_c", "yard_d"):
        nav.delete_map(name)
    with pytest.raises(NotFoundError):
        nav.get_map("yard_a")


def test_bitmap_upload(nav: Client) -> None:
    side = 40
    pixels = bytearray([255] * side * side)  # white: free
    for row in range(15, 25):
        pixels[row * side + 15 : row * side + 25] = bytes(10)  # a black block: occupied
    pgm = f"P5\n{side} {side}\n255\n".encode() + bytes(pixels)
    ok = nav.import_map_file("block", pgm, format=".pgm", size_m=(8.0, 8.0))
    assert ok.message.startswith("map 'block' imported with ")
    assert nav.get_map("block")["bounds"]["xmax"] - nav.get_map("block")["bounds"]["xmin"] == 8


def test_map_errors_carry_the_server_detail(nav: Client) -> None:
    with pytest.raises(NotFoundError) as info:
        nav.load_map("atlantis")
    assert info.value.status_code == 404
    assert info.value.detail == "no map named 'atlantis': GET /api/maps lists them"
    with pytest.raises(InvalidInputError) as bad:
        nav.create_map("broken", {"name": "broken"})
    assert bad.value.status_code == 422 and "bounds: required field is missing" in bad.value.detail
    with pytest.raises(ConflictError) as builtin:
        nav.delete_map("cluttered")
    assert builtin.value.detail == "map 'cluttered' is built in and cannot be deleted"


# -- the live map ---------------------------------------------------------------------------
def test_world_edits(nav: Client) -> None:
    before = nav.get_world().map_version
    added = nav.add_obstacle("polygon", [(2.0, -9.0), (3.0, -9.0), (3.0, -8.0)])
    assert added.id and added.map_version > before
    moved = nav.move_obstacle(added.id, 0.5, 0.0)
    assert moved.points[0] == (2.5, -9.0)
    assert nav.delete_obstacle(added.id).id == added.id
    with pytest.raises(NotFoundError) as info:
        nav.delete_obstacle(added.id)
    assert info.value.detail.startswith(f"no obstacle {added.id!r} on the live map")
    start = nav.set_start(-8.0, -8.0, math.pi / 4)
    assert start.applies == "now"
    assert math.isclose(nav.get_state().pose_true.x_m, -8.0, abs_tol=1e-6)
    goal = nav.set_goal(*NEAR_GOAL_XY_M)
    assert goal.goal_xy_m == NEAR_GOAL_XY_M
    assert nav.get_state().goal_xy_m == list(NEAR_GOAL_XY_M)
    ap = nav.add_access_point("ap1", 0.0, 0.0)
    assert ap.name == "ap1" and ap.map_version > goal.map_version


def test_a_bad_goal_is_refused_with_the_reason(nav: Client) -> None:
    with pytest.raises(InvalidInputError) as info:
        nav.set_goal(50.0, 0.0)
    assert info.value.status_code == 422
    assert info.value.detail.startswith("goals[0].x: 50.0 is outside bounds [-10, 10]")


# -- runs -----------------------------------------------------------------------------------
def test_run_to_a_goal(nav: Client) -> None:
    result = nav.run_to_goal(*NEAR_GOAL_XY_M, timeout_s=30.0, sim_time_limit_s=60.0)
    assert result.reached and result.ended == "finished" and result.run_state == "finished"
    assert result.stop_reason == "goal reached" and result.collisions == 0
    assert result.goal_xy_m == NEAR_GOAL_XY_M
    straight_m = math.dist((-7.5, -7.5), NEAR_GOAL_XY_M)
    assert 0.5 * straight_m < result.path_length_m < 3.0 * straight_m
    assert 0.0 < result.time_s < 60.0
    assert math.dist((result.final_pose.x_m, result.final_pose.y_m), NEAR_GOAL_XY_M) < 1.0


def test_a_run_that_outlasts_its_limits(nav: Client) -> None:
    limited = nav.run_to_goal(*FAR_GOAL_XY_M, timeout_s=30.0, sim_time_limit_s=2.0)
    assert not limited.reached and limited.ended == "time_limit"
    assert limited.run_state == "paused" and nav.get_mode().mode == "stop"
    nav.reset_run()
    nav.set_speed(1)  # real time: 0.3 s of wall time cannot reach the far corner
    nav.set_goal(*FAR_GOAL_XY_M)
    nav.start_run()
    with pytest.raises(RunTimeoutError, match=r"did not end within 0\.3 s of wall time"):
        nav.wait_for_result(timeout_s=0.3)
    assert nav.stop().mode == "stop"


def test_run_controls(nav: Client) -> None:
    idle = nav.get_run()
    assert idle.run_state == "idle" and idle.speed == "max"
    stepped = nav.step_run()  # one cycle; an idle run becomes paused
    assert stepped.run_state == "paused" and stepped.time_s > idle.time_s
    assert nav.set_speed(2.5).speed == "2.5"
    running = nav.start_run()
    assert running.run_state == "running" and running.mode == "auto"
    with pytest.raises(ConflictError) as busy:
        nav.step_run()
    assert busy.value.detail == "the run is going: pause it before single-stepping"
    assert nav.pause_run().run_state == "paused"
    stopped = nav.estop()
    assert stopped.mode == "stop" and nav.get_state().stop_reason == "emergency stop"
    assert nav.reset_run().run_state == "idle"
    with pytest.raises(InvalidInputError) as bad_speed:
        nav.set_speed("warp")
    assert "give 1 (real time), a factor such as 4, or max" in bad_speed.value.detail


def test_stop_needs_no_token(server: LiveServer, nav: Client) -> None:
    with Client(server.url) as viewer:
        assert viewer.stop().mode == "stop"
        assert viewer.estop().mode == "stop"


# -- mode, controller, planner, params ------------------------------------------------------
def test_mode_controller_planner_and_params(nav: Client) -> None:
    modes = nav.get_mode()
    assert modes.mode == "stop" and {"stop", "auto", "teleop"} <= set(modes.modes)
    assert nav.set_mode("auto").mode == "auto"
    with pytest.raises(InvalidInputError) as bad_mode:
        nav.set_mode("fly")
    assert bad_mode.value.detail.startswith("mode 'fly': choose stop, auto, teleop")
    controller = nav.get_controller()
    assert controller.name == "bbfh" and "vfh" in controller.available
    assert nav.set_controller("vfh").name == "vfh"
    planner = nav.get_planner()
    assert planner.planner == "map" and set(planner.available) == {"none", "grid", "map"}
    assert nav.set_planner("none").planner == "none"
    params = nav.get_params()
    assert params.sim_noise == "none" and params.nav
    written = nav.put_params(params.version, sim_noise="mult:0.1")
    assert written.version == params.version + 1 and written.sim_noise == "mult:0.1"
    with pytest.raises(ConflictError) as stale:
        nav.put_params(params.version, sim_noise="none")
    assert stale.value.detail.startswith("parameters changed since you read them")
    assert nav.update_params(sim_noise="none").sim_noise == "none"


# -- lease and teleop -----------------------------------------------------------------------
def test_lease(server: LiveServer, nav: Client) -> None:
    with Client(server.url, server.token, client_id="someone-else") as other:
        held = other.acquire_lease("other")
        assert held.you_hold_it and held.holder_name == "other"
        with pytest.raises(ConflictError) as busy:
            nav.acquire_lease("me")
        assert busy.value.detail.startswith("control is held by other: take over with")
        with pytest.raises(ConflictError) as blocked:
            nav.set_goal(*NEAR_GOAL_XY_M)
        assert blocked.value.detail.startswith("control is held by other")
        taken = nav.take_over_lease("me")
        assert taken.you_hold_it and "taken over from other by me" in taken.notice
        assert not other.get_lease().you_hold_it
        assert nav.release_lease().holder is None
        with other.holding_lease("other"):
            assert other.get_lease().you_hold_it
        assert nav.get_lease().holder is None


def test_teleop(nav: Client) -> None:
    with pytest.raises(ConflictError) as wrong_mode:
        nav.teleop(0.3, 0.0)
    assert wrong_mode.value.detail == "mode is 'stop': switch to teleop first (PUT /api/mode)"
    nav.set_mode("teleop")
    out = nav.teleop(0.3, 0.0)
    assert out.speed_mps == 0.3 and out.deadman_s == 0.5
    with pytest.raises(InvalidInputError) as too_fast:
        nav.teleop(100.0, 0.0)
    assert "speed_mps" in too_fast.value.detail  # the field, named by the server
    nav.stop()
    start = nav.get_state().pose_true
    nav.set_speed(4)
    with nav.teleop_session(name="driver") as drive:
        assert nav.get_lease().holder_name == "driver" and nav.get_mode().mode == "teleop"
        drive.send(0.5, 0.0)
        # Longer than the deadman: the keepalive keeps the robot going.
        deadline = time.monotonic() + 10.0
        moved_m = 0.0
        while moved_m < 1.0 and time.monotonic() < deadline:
            time.sleep(0.1)
            p = nav.get_state().pose_true
            moved_m = math.dist((p.x_m, p.y_m), (start.x_m, start.y_m))
        assert moved_m >= 1.0 and drive.error is None
    assert nav.get_mode().mode == "stop" and nav.get_lease().holder is None


# -- telemetry ------------------------------------------------------------------------------
def test_telemetry_stream(nav: Client) -> None:
    with nav.telemetry(rate_hz=20) as tel:
        first = tel.next_state(timeout_s=10.0)
        assert isinstance(first, StateOut) and first.run_state == "idle"
        assert tel.protocol == "nfnav.v1" and tel.world is not None
        assert tel.world.map["name"] == "cluttered"
        with pytest.raises(TelemetryTimeoutError):
            tel.next_state(timeout_s=0.3)  # an idle session publishes nothing new
        nav.set_goal(*FAR_GOAL_XY_M)
        nav.start_run()
        states = list(tel.states(max_messages=10, duration_s=20.0))
        assert len(states) == 10
        seqs = [s.seq for s in states]
        assert seqs == sorted(seqs) and len(set(seqs)) == 10
        assert states[-1].time_s > 0.0 and states[-1].run_state == "running"
        assert tel.world.map_version > first.map_version  # the goal edit came as a world
        nav.stop()
    assert tel.closed


def test_telemetry_stops_from_another_thread(nav: Client) -> None:
    tel = nav.telemetry()
    timer = threading.Timer(0.5, tel.close)
    timer.start()
    try:
        received = sum(1 for _ in tel)  # blocks (idle session) until closed
    finally:
        timer.cancel()
        tel.close()
    assert received == 1  # the snapshot


# -- errors ---------------------------------------------------------------------------------
def test_a_wrong_token_is_a_401_with_the_detail(server: LiveServer, nav: Client) -> None:
    with Client(server.url, token="wrong") as intruder:
        assert intruder.get_state().run_state == "idle"  # watching from loopback is allowed
        with pytest.raises(AuthError) as info:
            intruder.start_run()
        with pytest.raises(AuthError) as lease:
            intruder.acquire_lease()
    err = info.value
    assert isinstance(err, ApiError) and err.status_code == 401
    assert err.detail == (
        "this action needs the token printed by 'nfnav serve': send 'Authorization: Bearer T'"
    )
    assert err.method == "POST" and err.url.endswith("/api/run/start")
    assert lease.value.detail.startswith("taking control needs the token printed by")
    # Verbatim: the detail is exactly what the server answered.
    raw = httpx.post(f"{server.url}/api/run/start", headers={"Authorization": "Bearer wrong"})
    assert raw.status_code == 401 and raw.json()["detail"] == err.detail


def test_an_unreachable_server_names_the_url() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nobody listens there
    url = f"http://127.0.0.1:{port}"
    with Client(url, "t", timeout_s=2.0) as nobody:
        with pytest.raises(ServerUnreachableError) as info:
            nobody.get_state()
        assert isinstance(info.value, ConnectionError)
        assert f"cannot reach the nfnav server at {url}/api/state" in str(info.value)
        with pytest.raises(ServerUnreachableError, match=re.escape(f"127.0.0.1:{port}")):
            nobody.telemetry(open_timeout_s=2.0)
        with pytest.raises(ServerUnreachableError, match=r"no answer within 0\.2 s"):
            nobody.wait_until_ready(timeout_s=0.2)
    with pytest.raises(ValueError, match="give http://HOST:PORT"):
        Client("localhost:8000")
