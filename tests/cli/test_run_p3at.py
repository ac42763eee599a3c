"""``nfnav run --backend p3at`` drives the emulated P3-AT over the real protocol (TCP, pty)."""

from __future__ import annotations

import json
import math

import pytest

from cli.main import main
from core.bench.runner import default_maps_dir
from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
from core.maps import load_map
from core.maps.model import Bounds, Map, rectangle
from core.types import Pose2D
from tests.drivers.emulator_helpers import emulator_process


@pytest.mark.parametrize("pty", [False, True], ids=["tcp", "pty"])
def test_run_on_the_emulated_robot_reaches_the_goal_of_a_built_in_map(capsys, tmp_path, pty):
    """The built-in autolab16 scenario (about a minute of real time): the emulator serves
    the same world, the navigator sees it only through the P3-AT's sonar and odometry.

    The robot is ``nfnav emulate`` in a process of its own, as a real one is: beside this
    one on a busy machine, its SIPs must not wait for this process's interpreter lock."""
    world = load_map(default_maps_dir() / "autolab16.json")
    ((start_name, goal_name),) = [(s.name, g.name) for s, g in world.scenario_pairs()][:1]
    goal = world.goal(goal_name)
    where = ["--pty"] if pty else ["--tcp", "0"]
    args = ["p3at", *where, "--map", "autolab16", "--start", start_name, "--report"]
    with emulator_process([*args, "--duration", "600"], tmp_path / "emulator.log") as child:
        code = main(
            ["run", "--backend", "p3at", "--port", child.urls["p3at"], "--map", "autolab16",
             "--max-time", "150", "--json"]
        )  # fmt: skip
        child.stop()
        report = child.report()
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] is True and out["backend"] == "p3at"
    assert out["stop_reason"] == "goal reached" and out["steps"] > 100
    true = report["true_pose"]
    assert math.hypot(true["x_m"] - goal.x_m, true["y_m"] - goal.y_m) < 0.8
    assert report["collisions"] == 0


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


def test_robot_flags_without_the_robot_backend_are_refused(capsys):
    code = main(["run", "--map", "u_trap", "--hub", "socket://127.0.0.1:8102"])
    err = capsys.readouterr().err
    assert code == 2 and "--hub" in err and "add --backend p3at" in err
