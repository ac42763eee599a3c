"""Recording from the console: REST start/stop on a real session, read back with
``core.record.read_recording``; the lease and name rules; a recorder that fails mid-run."""

from __future__ import annotations

import itertools
import logging
import math
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.record import read_recording, yaw_of
from tests.server.conftest import AUTH, TOKEN, make_client
from tests.server.test_run import RUN_DEADLINE_S

ALICE = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "alice-laptop"}
BOB = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "bob-tablet"}


def wait_for(
    client: TestClient, pred: Callable[[dict[str, Any]], bool], timeout_s: float = 20.0
) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    st: dict[str, Any] = {}
    while time.monotonic() < deadline:
        st = client.get("/api/state").json()
        if pred(st):
            return st
        time.sleep(0.05)
    raise AssertionError(f"condition not met in {timeout_s} s; last record {st.get('record')}")


@pytest.fixture
def rec_dir(tmp_path: Path) -> Path:
    return tmp_path / "recordings"


@pytest.fixture
def client(tmp_path: Path, rec_dir: Path) -> Iterator[TestClient]:
    # 4x real time: a few simulated seconds pass in about a second of wall time.
    with make_client(tmp_path, speed="4", record_dir=str(rec_dir)) as c:
        yield c


def events(path: Path) -> list[dict[str, Any]]:
    return [msg for _t, msg in read_recording(path).get("/events")]


def test_a_recording_started_by_rest_holds_the_run_and_who_acted(
    client: TestClient, rec_dir: Path
) -> None:
    assert client.post("/api/lease", json={"name": "Alice"}, headers=ALICE).status_code == 200
    r = client.post("/api/record/start", headers=ALICE)
    assert r.status_code == 200, r.text
    started = r.json()
    assert started["recording"] is True and started["file"].endswith("_cluttered_bbfh.mcap")
    assert started["folder"] == str(rec_dir)
    assert client.get("/api/state").json()["record"]["recording"] is True

    assert client.post("/api/run/start", headers=ALICE).status_code == 200
    wait_for(client, lambda s: s["time_s"] > 3.0)
    assert client.put("/api/run/speed", json={"speed": "2"}, headers=ALICE).status_code == 200
    assert client.put("/api/mode", json={"mode": "teleop"}, headers=ALICE).status_code == 200
    sent: list[float] = []
    for _ in range(6):  # one burst: one teleop event as it starts, not one per command
        r = client.post(
            "/api/teleop", json={"speed_mps": 0.3, "turn_rate_radps": 0.2}, headers=ALICE
        )
        assert r.status_code == 200
        sent.append(time.monotonic())
        time.sleep(0.05)
    # A loaded machine may delay a request past the deadman (0.5 s): that is a new burst.
    bursts = 1 + sum(b - a > 0.45 for a, b in itertools.pairwise(sent))
    wait_for(client, lambda s: s["command"]["speed_mps"] == 0.0)  # the deadman ended it
    body = {"kind": "circle", "points": [[2.0, -3.0]], "radius_m": 0.3}
    added = client.post("/api/world/obstacles", json=body, headers=ALICE).json()
    version = client.get("/api/params").json()["version"]
    r = client.put("/api/params", json={"version": version, "sim_noise": "thesis"}, headers=ALICE)
    assert r.status_code == 200
    client.post("/api/run/stop", headers={"X-Nfnav-Client": "passer-by"})  # no token needed
    wait_for(client, lambda s: s["record"]["bytes"] > 0)

    r = client.post("/api/record/stop", headers=ALICE)
    assert r.status_code == 200, r.text
    stopped = r.json()
    assert stopped["recording"] is False and stopped["last_file"] == started["file"]
    assert stopped["control_thread_us_median"] > 0 and stopped["writer_us_median"] > 0
    path = rec_dir / started["file"]
    rec = read_recording(path)
    assert not rec.truncated
    assert rec.meta["map"] == "cluttered" and rec.meta["started_by"] == "Alice"

    poses = rec.get("/robot/pose/true")
    cmds = rec.get("/cmd")
    assert len(poses) > 30 and len(cmds) == len(poses)
    assert any(msg["speed_mps"] > 0.1 for _t, msg in cmds)
    assert len(rec.get("/sonar")) == len(poses) and rec.get("/map") and rec.get("/grid")
    times = [t for t, _m in poses]
    # Strictly: after the noise edit (a new simulator, its clock at 0 again) the log goes
    # on one step later; the new run's first frame does not share the last one's time.
    assert all(b > a for a, b in itertools.pairwise(times)), times

    # Each frame's true pose is the one its observation saw (before the command acted):
    # the session's trajectory holds, at each time, the pose the robot had then. (Until the
    # noise edit: a new simulator starts its clock at 0 again, and the recording's log time
    # goes on one step after where it was.)
    trajectory = client.get("/api/trajectory").json()
    columns = zip(*(trajectory[k] for k in ("time_s", "x_m", "y_m", "heading_rad")), strict=True)
    at: dict[float, tuple[float, float, float]] = {}
    for t, x, y, h in columns:
        if at and round(t, 6) <= max(at):
            break
        at[round(t, 6)] = (x, y, h)
    checked = 0
    for t, msg in poses[1:]:
        if round(t, 6) in at:
            x, y, h = at[round(t, 6)]
            p = msg["pose"]
            assert math.isclose(p["position"]["x"], x, abs_tol=1e-9)
            assert math.isclose(p["position"]["y"], y, abs_tol=1e-9)
            assert math.isclose(
                math.remainder(yaw_of(p["orientation"]) - h, math.tau), 0.0, abs_tol=1e-9
            )
            checked += 1
    assert checked > 20

    marks = [(e["kind"], e["detail"], e["who"]) for e in events(path)]
    by_alice = {k for k, _d, w in marks if w == "Alice"}
    assert {"record", "run", "speed", "mode", "teleop", "map_edit", "params"} <= by_alice
    teleop = [d for k, d, _w in marks if k == "teleop"]
    assert 1 <= len(teleop) // 2 <= bursts and len(teleop) % 2 == 0, teleop
    for started, ended in zip(teleop[::2], teleop[1::2], strict=True):
        assert started.startswith("started (0.30 m/s, 0.20 rad/s)") and "deadman" in ended
    assert ("run", "start (mode stop -> auto)", "Alice") in marks
    assert ("mode", "auto -> teleop", "Alice") in marks
    assert ("map_edit", f"obstacle {added['id']} added (circle)", "Alice") in marks
    assert any(k == "params" and "sim_noise=thesis" in d for k, d, _w in marks)
    assert ("stop", "stopped by the operator", "passer-by") in marks
    assert marks[-1] == ("record", "stopped: stopped by Alice", "Alice")
    log = [m["message"] for _t, m in rec.get("/log")]
    assert "mode: auto -> teleop" in log


def test_record_routes_follow_the_lease_and_refuse_bad_names(
    client: TestClient, rec_dir: Path
) -> None:
    assert client.post("/api/record/start").status_code == 401  # no token
    assert client.post("/api/lease", json={"name": "Bob"}, headers=BOB).status_code == 200
    r = client.post("/api/record/start", headers=ALICE)
    assert r.status_code == 409 and "Bob" in r.json()["detail"]
    for bad in ("../escape", "a/b", ".hidden", "two..dots", "spa ce", "x" * 101):
        r = client.post("/api/record/start", params={"name": bad}, headers=BOB)
        assert r.status_code == 422, (bad, r.text)
        assert r.json()["type"] == "error"
    assert client.post("/api/record/stop", headers=BOB).status_code == 409  # nothing runs
    r = client.post("/api/record/start", params={"name": "demo-1"}, headers=BOB)
    assert r.status_code == 200 and r.json()["file"] == "demo-1.mcap"
    assert client.post("/api/record/stop", headers=ALICE).status_code == 409  # Bob's lease
    again = client.post("/api/record/start", params={"name": "demo-2"}, headers=BOB)
    assert again.status_code == 409 and "already recording to demo-1.mcap" in again.json()["detail"]
    # The file being written is listed but not served until it is closed.
    listed = client.get("/api/recordings").json()["recordings"]
    assert [(x["name"], x["recording"]) for x in listed] == [("demo-1.mcap", True)]
    assert client.get("/api/recordings/demo-1.mcap").status_code == 409
    assert client.post("/api/record/stop", headers=BOB).status_code == 200
    assert (
        client.post("/api/record/start", params={"name": "demo-1"}, headers=BOB).status_code == 409
    )
    r = client.get("/api/recordings/demo-1.mcap")
    assert r.status_code == 200 and r.content.startswith(b"\x89MCAP0\r\n")
    assert "demo-1.mcap" in r.headers["content-disposition"]


def test_downloads_reach_nothing_outside_the_record_folder(
    client: TestClient, rec_dir: Path, tmp_path: Path
) -> None:
    rec_dir.mkdir(parents=True, exist_ok=True)
    secret = tmp_path / "secret.mcap"
    secret.write_bytes(b"not for you")
    (rec_dir / "link.mcap").symlink_to(secret)
    (rec_dir / "notes.txt").write_text("hello")
    for path, codes in (
        ("/api/recordings/..%2Fsecret.mcap", {404, 422}),
        ("/api/recordings/%2E%2E%2Fsecret.mcap", {404, 422}),
        ("/api/recordings/..%5Csecret.mcap", {422}),
        ("/api/recordings/.hidden.mcap", {422}),
        ("/api/recordings/notes.txt", {422}),
        ("/api/recordings/link.mcap", {404}),  # a link out of the folder
        ("/api/recordings/missing.mcap", {404}),
        ("/api/recordings/../secret.mcap", {404}),
    ):
        r = client.get(path)
        assert r.status_code in codes, (path, r.status_code, r.text)
        assert b"not for you" not in r.content
        assert r.json()["type"] == "error"
    names = [x["name"] for x in client.get("/api/recordings").json()["recordings"]]
    assert "notes.txt" not in names


def test_a_recorder_that_fails_mid_run_stops_with_a_reason_and_the_loop_goes_on(
    client: TestClient, rec_dir: Path, caplog: pytest.LogCaptureFixture
) -> None:
    client.post("/api/record/start", params={"name": "doomed"}, headers=AUTH)
    client.post("/api/run/start", headers=AUTH)
    wait_for(client, lambda s: s["time_s"] > 1.0)
    with caplog.at_level(logging.WARNING, logger="server.recording"):
        shutil.rmtree(rec_dir)  # the folder goes away under the writer
        st = wait_for(client, lambda s: not s["record"]["recording"], timeout_s=10.0)
    assert "doomed.mcap" in st["record"]["error"] and "removed" in st["record"]["error"]
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("doomed.mcap" in m and "goes on" in m for m in warned), warned
    # The loop did not notice: the run goes on, the robot keeps moving.
    t0 = st["time_s"]
    later = wait_for(client, lambda s: s["time_s"] > t0 + 1.0 or s["run_state"] == "finished")
    assert later["run_state"] in ("running", "finished") and later["stop_reason"] in (
        "",
        "goal reached",
    )
    assert client.get("/api/record").json()["error"] == st["record"]["error"]
    # A new recording recreates the folder.
    assert client.post("/api/record/start", headers=AUTH).status_code == 200
    assert rec_dir.is_dir()


def test_every_run_recorded_and_a_broken_folder_does_not_stop_the_next_run(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "runs"
    with make_client(tmp_path, record=str(folder)) as client:  # serve --record DIR, speed max
        r = client.post("/api/run/start", headers=AUTH)
        assert r.status_code == 200
        st = wait_for(
            client,
            lambda s: s["run_state"] == "finished" and s["record"]["last_file"],
            RUN_DEADLINE_S,
        )
        first = folder / st["record"]["last_file"]
        assert st["record"]["recording"] is False  # the run's end ended its recording
        rec = read_recording(first)
        assert not rec.truncated and rec.meta["auto"] is True
        kinds = [(e["kind"], e["detail"]) for e in events(first)]
        assert ("run", "finished: goal reached") in kinds and ("goal", "reached") in kinds
        assert kinds[-1][0] == "record" and "goal reached" in kinds[-1][1]

        # The folder becomes unusable (a file where it was: even root cannot write there).
        shutil.rmtree(folder)
        folder.write_text("in the way")
        client.post("/api/run/reset", headers=AUTH)
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        st = wait_for(client, lambda s: s["run_state"] == "finished", RUN_DEADLINE_S)
        assert st["record"]["recording"] is False
        assert "recording the run failed" in st["record"]["error"]
        assert "record folder" in st["record"]["error"]
        assert st["goal_reached"] is True  # the run itself went on to the goal


def test_a_recording_on_a_robot_holds_its_link_and_the_lost_link(tmp_path: Path) -> None:
    """The emulated P3-AT in this process (the link is dropped from inside it)."""
    from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
    from core.plan.factory import make_controller
    from core.robots import load_robot
    from tests.drivers.emulator_helpers import START
    from tests.server.test_p3at_backend import console, robot_map

    make_controller("bbfh", load_robot("p3at"), "map")  # compiled kernels before the link
    device = P3ATDevice(robot_map(), START, EmulatorConfig())
    with (
        DeviceServer(device, port=0) as robot,
        console(tmp_path, robot.url, record_dir=str(tmp_path / "rec")) as client,
    ):
        wait_for(client, lambda s: s["link"] is not None and s["link"]["state"] == "connected")
        assert client.post("/api/record/start", params={"name": "robot"}, headers=AUTH).is_success
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        wait_for(client, lambda s: s["speed_mps"] > 0.1 and s["record"]["bytes"] > 0, 10.0)
        robot.drop_client()
        wait_for(client, lambda s: s["mode"] == "stop" and "lost" in s["stop_reason"], 5.0)
        wait_for(client, lambda s: s["link"]["state"] == "connected", 5.0)
        time.sleep(0.3)
        assert client.post("/api/record/stop", headers=AUTH).status_code == 200
    rec = read_recording(tmp_path / "rec" / "robot.mcap")
    links = [m for _t, m in rec.get("/robot/link")]
    assert links and links[0]["state"] == "connected" and "sip_count" in links[0]
    assert rec.meta["backend"] == "p3at"
    link = [(m["detail"], m["who"]) for _t, m in rec.get("/events") if m["kind"] == "link"]
    assert all(who == "driver" for _d, who in link)
    details = [d for d, _w in link]
    assert any(d.startswith("the driver stopped the robot: link lost") for d in details), details
    assert any(d.startswith("connected -> ") for d in details)  # the link went down ...
    assert details[-1].endswith(" -> connected")  # ... and came back
    warned = [m["message"] for _t, m in rec.get("/log") if m["level"] == 3]
    assert any(w.startswith("link: the driver stopped the robot") for w in warned)
    poses = rec.get("/robot/pose/true")
    assert len(poses) > 5 and [t for t, _m in poses] == sorted(t for t, _m in poses)


def test_record_settings_and_a_record_folder_that_cannot_be_made(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cli.main import main
    from server.settings import SettingsError, load_settings

    every = load_settings({"record": str(tmp_path / "a")}, {})
    assert every.record_dir == tmp_path / "a" and every.record_runs is True
    folder_only = load_settings({}, {"NFNAV_RECORD_DIR": str(tmp_path / "b")})
    assert folder_only.record_dir == tmp_path / "b" and folder_only.record_runs is False
    assert load_settings({}, {}).record_dir is None
    with pytest.raises(SettingsError, match="give one folder"):
        load_settings({"record": "a", "record_dir": "b"}, {})
    with pytest.raises(SettingsError, match="record_queue_frames"):
        load_settings({"record_queue_frames": "0"}, {})
    blocker = tmp_path / "a-file"
    blocker.write_text("in the way")
    assert main(["serve", "--port", "0", "--no-3d", "--record", str(blocker / "runs")]) == 2
    err = capsys.readouterr().err
    assert f"record folder {blocker / 'runs'}" in err and "cannot create it" in err
