"""``nfnav run --backend p3at`` drives the emulated P3-AT over the real protocol (TCP)."""

from __future__ import annotations

import json
import math

from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
from core.maps.model import Bounds, Map, rectangle
from core.types import Pose2D
from server.cli import main


def test_run_on_the_emulated_robot_reaches_the_goal(capsys, tmp_path):
    world = Map(
        "hall",
        Bounds(-3.0, -3.0, 6.0, 3.0),
        (rectangle(2.0, 1.2, 2.6, 2.5),),
    )
    start = Pose2D(0.0, 0.0, 0.0)
    with DeviceServer(P3ATDevice(world, start, EmulatorConfig()), port=0) as srv:
        code = main(
            [
                "run",
                "--backend",
                "p3at",
                "--port",
                srv.url,
                "--map",
                "cluttered",
                "--start",
                "0,0,0",
                "--goal",
                "2.5,0",
                "--max-time",
                "40",
                "--json",
            ]
        )
        with srv.lock:
            true = srv.device.true_pose
            collisions = srv.device.simulator.collisions
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] is True and out["backend"] == "p3at"
    assert out["stop_reason"] == "goal reached" and out["steps"] > 10
    assert math.hypot(true.x_m - 2.5, true.y_m) < 0.6
    assert collisions == 0


def test_run_on_p3at_needs_a_port(capsys):
    code = main(["run", "--backend", "p3at", "--goal", "1,0"])
    assert code == 2
    assert "--port URL" in capsys.readouterr().err


def test_run_on_p3at_reports_a_refused_connection(capsys):
    code = main(["run", "--backend", "p3at", "--port", "socket://127.0.0.1:9", "--goal", "1,0"])
    assert code == 1
    assert "cannot connect to the P3-AT" in capsys.readouterr().err


def test_run_with_a_hub_drives_on_the_localiser_estimate(capsys, tmp_path):
    """``--hub``: the hub's IMU and RSSI (same simulated body) feed the fusion localiser."""
    import threading

    from core.drivers.hub import HubDevice, HubEmulatorConfig
    from core.maps import dumps_map
    from core.maps.model import AccessPoint

    world = Map(
        "hall",
        Bounds(-3.0, -3.0, 6.0, 3.0),
        (rectangle(2.0, 1.2, 2.6, 2.5),),
        access_points=(AccessPoint("ap1", -2.0, 2.5), AccessPoint("ap2", 5.0, -2.5)),
    )
    path = tmp_path / "hall.json"
    path.write_text(dumps_map(world))
    start = Pose2D(0.0, 0.0, 0.0)
    robot = P3ATDevice(world, start, EmulatorConfig())
    hub = HubDevice(robot.simulator, world, HubEmulatorConfig(), steps_sim=False)
    lock = threading.Lock()
    with (
        DeviceServer(robot, port=0, lock=lock) as srv,
        DeviceServer(hub, port=0, lock=lock, name="hub") as hub_srv,
    ):
        code = main(
            [
                "run", "--backend", "p3at", "--port", srv.url, "--hub", hub_srv.url,
                "--hard-iron", "0.0981,-1.5143,1.1018", "--map", str(path),
                "--start", "0,0,0", "--goal", "2.5,0", "--max-time", "40", "--json",
            ]
        )  # fmt: skip
        with lock:
            true = robot.true_pose
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] is True and out["pose"] == "estimate"
    final = out["final_pose"]
    assert math.hypot(final["x_m"] - true.x_m, final["y_m"] - true.y_m) < 0.3
    assert math.hypot(true.x_m - 2.5, true.y_m) < 0.7


def test_hard_iron_needs_a_hub(capsys):
    code = main(
        ["run", "--backend", "p3at", "--port", "loop://", "--hard-iron", "1,2,3", "--goal", "1,0"]
    )
    assert code == 2
    assert "--hub" in capsys.readouterr().err
