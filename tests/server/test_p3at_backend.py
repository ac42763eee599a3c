"""The console on a P3-AT: the emulated robot over TCP, the real server, in real time.

Stop is the default (nothing moves until the operator starts); a run reaches the goal on
the robot's own SIP clock; the link pulled mid-run puts the console in stop with the
driver's reason, and the robot moves again only when the operator starts again; e-stop
reaches the robot at once; simulator-only requests are refused with a reason; with a sensor
hub the localiser's estimate drives the navigator.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.drivers.arcos import Command as Arcos
from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
from core.drivers.hub import HubDevice, HubEmulatorConfig
from core.maps import AccessPoint, Goal, Map, StartPose, dumps_map
from tests.drivers.emulator_helpers import START, room
from tests.server.conftest import AUTH, make_client
from tests.server.test_run import wait_for

GOAL_XY_M = (1.8, 0.6)


def robot_map(access_points: tuple[AccessPoint, ...] = ()) -> Map:
    base = room()
    return Map(
        name="robot-room",
        bounds=base.bounds,
        obstacles=base.obstacles,
        starts=(StartPose("dock", START.x_m, START.y_m, START.heading_rad),),
        goals=(Goal("near", *GOAL_XY_M),),
        access_points=access_points,
    )


@pytest.fixture
def emulator() -> Iterator[DeviceServer[P3ATDevice]]:
    dev = P3ATDevice(robot_map(), START, EmulatorConfig())
    with DeviceServer(dev, port=0) as srv:
        yield srv


def console(tmp_path: Path, robot_url: str, **flags: object) -> TestClient:
    path = tmp_path / "robot-room.json"
    path.write_text(dumps_map(robot_map(flags.pop("access_points", ()))))  # type: ignore[arg-type]
    return make_client(
        tmp_path, backend="p3at", robot_url=robot_url, map=str(path), speed="1", **flags
    )


def true_x(srv: DeviceServer[P3ATDevice]) -> float:
    with srv.lock:
        return srv.device.true_pose.x_m


def test_stop_is_the_default_and_a_run_reaches_the_goal(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url) as client:
        st = wait_for(client, lambda s: s["link"] is not None and s["link"]["sip_count"] > 3, 3.0)
        assert st["backend"] == "p3at" and st["mode"] == "stop"
        assert st["link"]["state"] == "connected" and st["link"]["stopped"]
        assert st["link"]["robot_name"] == "nfnav-emulator"
        assert st["stop_reason"] == "stop is the default mode"
        # The console cycles on the robot's SIPs even while stopped: sonar and time move.
        t0 = st["time_s"]
        st = wait_for(client, lambda s: s["time_s"] > t0 + 0.5, 2.0)
        assert any(r is not None and r < 5.0 for r in st["sonar"]["ranges_m"])
        assert true_x(emulator) == pytest.approx(0.0, abs=1e-6)  # nothing moved
        with emulator.lock:
            heard = [c.number for _, c in emulator.device.received]
        motion = {Arcos.VEL, Arcos.RVEL, Arcos.VEL2, Arcos.ROTATE, Arcos.MOVE}
        assert heard and not motion & set(heard)  # in stop no motion command goes out
        session = client.get("/api/session").json()
        assert session["backend"] == "p3at"

        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        st = wait_for(client, lambda s: s["run_state"] == "finished", 40.0)
        assert st["goal_reached"] and st["stop_reason"] == "goal reached"
        assert st["link"]["stopped"]  # the robot is latched in stop at the goal
        with emulator.lock:
            true = emulator.device.true_pose
            collisions = emulator.device.simulator.collisions
        assert math.hypot(true.x_m - GOAL_XY_M[0], true.y_m - GOAL_XY_M[1]) < 0.6
        assert collisions == 0
        # The odometry shown (pose_true on a robot = odometry placed at the start) follows.
        odom = st["pose_odom"]
        assert odom == st["pose_true"]
        assert math.hypot(odom["x_m"] - true.x_m, odom["y_m"] - true.y_m) < 0.1


def test_pulled_link_stops_the_console_and_only_the_operator_resumes(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url) as client:
        wait_for(client, lambda s: s["link"]["state"] == "connected", 3.0)
        assert client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH).status_code == 200
        driving = threading.Event()

        def hold_forward() -> None:  # an operator holding the forward key at 10 Hz
            while driving.is_set():
                client.post(
                    "/api/teleop", json={"speed_mps": 0.25, "turn_rate_radps": 0.0}, headers=AUTH
                )
                time.sleep(0.1)

        driving.set()
        keys = threading.Thread(target=hold_forward, daemon=True)
        keys.start()
        try:
            wait_for(client, lambda s: s["speed_mps"] > 0.2, 5.0)
            pulled = time.monotonic()
            emulator.drop_client()
            st = wait_for(client, lambda s: s["mode"] == "stop", 2.0)
            stopped_after_s = time.monotonic() - pulled
        finally:
            driving.clear()
            keys.join()
        assert stopped_after_s < 0.5 + 0.3  # the driver's 500 ms, plus one state poll
        assert "link lost" in st["stop_reason"] or "no SIP" in st["stop_reason"]
        # The client reconnects by itself, but the robot stays stopped ...
        st = wait_for(client, lambda s: s["link"]["state"] == "connected", 5.0)
        assert st["link"]["reconnects"] >= 1 and st["link"]["stopped"] and st["mode"] == "stop"
        r = client.post(
            "/api/teleop", json={"speed_mps": 0.25, "turn_rate_radps": 0.0}, headers=AUTH
        )
        assert r.status_code == 409  # teleop commands need teleop mode chosen again
        time.sleep(0.8)  # the body coasts to rest
        x0 = true_x(emulator)
        time.sleep(0.5)
        assert true_x(emulator) == pytest.approx(x0, abs=2e-3)
        # ... until the operator asks again.
        assert client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH).status_code == 200
        for _ in range(8):
            client.post(
                "/api/teleop", json={"speed_mps": 0.25, "turn_rate_radps": 0.0}, headers=AUTH
            )
            time.sleep(0.1)
        assert true_x(emulator) > x0 + 0.05
        # The track continued across the reconnection (odometry restarted at zero). Compared
        # once the robot stands (the deadman stops it), so the state's age does not count.
        wait_for(client, lambda s: s["command"]["speed_mps"] == 0.0, 5.0)
        time.sleep(1.0)
        st = client.get("/api/state").json()
        assert st["pose_true"]["x_m"] == pytest.approx(true_x(emulator), abs=0.15)


def test_e_stop_reaches_the_robot_at_once(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url) as client:
        wait_for(client, lambda s: s["link"]["state"] == "connected", 3.0)
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        wait_for(client, lambda s: s["speed_mps"] > 0.1, 5.0)
        issued = time.monotonic()
        r = client.post("/api/run/estop")  # no token, no lease: anyone may
        assert r.status_code == 200
        with emulator.lock:
            received = list(emulator.device.received)
        at = next(t for t, c in received if c.number == Arcos.E_STOP)
        assert at - issued < 0.05
        st = client.get("/api/state").json()
        assert st["mode"] == "stop" and st["stop_reason"] == "emergency stop"
        assert st["link"]["stopped"] and st["link"]["stop_reason"] == "emergency stop"


def test_simulator_only_requests_are_refused_with_a_reason(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url) as client:
        r = client.post("/api/run/step", headers=AUTH)
        assert r.status_code == 409 and "real time" in r.json()["detail"]
        r = client.put("/api/run/speed", json={"speed": "max"}, headers=AUTH)
        assert r.status_code == 409 and "simulator setting" in r.json()["detail"]
        version = client.get("/api/params").json()["version"]
        r = client.put(
            "/api/params", json={"version": version, "sim_noise": "thesis"}, headers=AUTH
        )
        assert r.status_code == 422 and "sonars are real" in r.json()["detail"]
        # Setting the start says where the robot stands: the odometry is re-anchored.
        r = client.put(
            "/api/world/start",
            json={"x_m": 1.0, "y_m": -2.0, "heading_rad": math.pi / 2},
            headers=AUTH,
        )
        assert r.status_code == 200
        st = wait_for(client, lambda s: abs(s["pose_true"]["x_m"] - 1.0) < 1e-4, 2.0)
        assert st["pose_true"]["y_m"] == pytest.approx(-2.0, abs=1e-4)
        assert st["pose_true"]["heading_rad"] == pytest.approx(math.pi / 2, abs=1e-4)


def test_unreachable_robot_is_a_clear_error(tmp_path: Path) -> None:
    from core.drivers.errors import DriverError

    with pytest.raises(DriverError, match=re.escape("127.0.0.1:9")):
        console(tmp_path, "socket://127.0.0.1:9")


def _run_to_the_end(client: TestClient, timeout_s: float) -> dict[str, object]:
    """Start the run and wait until it finishes, starting it again as an operator would
    when the driver stopped it: the emulator shares this process (and a loaded machine's
    cores), so a SIP may now and then come later than the driver's 500 ms, which stops the
    robot, as it must. What is tested here is where the run ends, not the link."""
    deadline = time.monotonic() + timeout_s
    starts = 0
    while time.monotonic() < deadline:
        st: dict[str, object] = client.get("/api/state").json()
        if st["run_state"] == "finished":
            return st
        link = st["link"]
        assert isinstance(link, dict)
        idle = st["run_state"] != "running" and link["state"] == "connected" and starts < 5
        if idle and client.post("/api/run/start", headers=AUTH).status_code == 200:
            starts += 1
        time.sleep(0.1)
    raise AssertionError(f"the run did not finish in {timeout_s} s ({starts} starts)")


def test_hub_feeds_the_localiser_and_the_navigator_drives_on_it(tmp_path: Path) -> None:
    aps = (AccessPoint("ap1", -3.0, 3.0), AccessPoint("ap2", 4.0, -3.0))
    dev = P3ATDevice(robot_map(aps), START, EmulatorConfig())
    hub = HubDevice(dev.simulator, robot_map(aps), HubEmulatorConfig(), steps_sim=False)
    lock = threading.Lock()
    with (
        DeviceServer(dev, port=0, lock=lock) as robot_srv,
        DeviceServer(hub, port=0, lock=lock, name="hub") as hub_srv,
        console(
            tmp_path,
            robot_url=robot_srv.url,
            hub_url=hub_srv.url,
            hard_iron="0.0981,-1.5143,1.1018",  # the emulated hub's magnetometer offset
            access_points=aps,
        ) as client,
    ):
        st = wait_for(client, lambda s: s["pose_est"] is not None and s["attitude_est"], 5.0)
        assert st["link"]["hub"]["state"] == "connected"
        st = _run_to_the_end(client, timeout_s=90.0)
        with lock:
            true = dev.true_pose
        est = st["pose_est"]
        # The navigator drove on the estimate: it stopped where the estimate met the goal.
        assert math.hypot(est["x_m"] - GOAL_XY_M[0], est["y_m"] - GOAL_XY_M[1]) < 0.5
        assert math.hypot(est["x_m"] - true.x_m, est["y_m"] - true.y_m) < 0.3
        heading_error = math.remainder(est["heading_rad"] - true.heading_rad, math.tau)
        assert abs(heading_error) < 0.1


def test_a_silent_robot_stops_the_run_and_the_console_says_so(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url) as client:
        wait_for(client, lambda s: s["link"]["state"] == "connected", 3.0)
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        wait_for(client, lambda s: s["speed_mps"] > 0.1, 5.0)
        with emulator.lock:
            emulator.device.faults.silent = True  # SIPs stop; commands are still obeyed
        went_silent = time.monotonic()
        st = wait_for(client, lambda s: s["mode"] == "stop", 2.0)
        assert time.monotonic() - went_silent < 0.5 + 0.35  # 500 ms, a tick, one poll
        assert "no SIP" in st["stop_reason"] and st["run_state"] == "paused"
        # The driver's E_STOP reached the robot, which still listens.
        with emulator.lock:
            heard = [c.number for _, c in emulator.device.received]
            speed = emulator.device.motion.speed_mps
        assert Arcos.E_STOP in heard and speed == 0.0
