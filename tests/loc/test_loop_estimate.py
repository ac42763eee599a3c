"""Closed loop on the estimate: the navigator drives on the localiser fed by simulated sensors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.bench.episode import EpisodeConfig, run_episode
from core.loop import ControlLoop, make_onboard_localisation
from core.maps import load_map
from core.nav.registry import make_navigator
from core.robots import load_robot
from core.sim import SimConfig, Simulator
from core.types import Command, Pose2D

MAPS = Path(__file__).resolve().parents[2] / "maps"


def _episode(map_name: str, pose_source: str, seed: int = 0):  # type: ignore[no-untyped-def]
    m = load_map(MAPS / f"{map_name}.json")
    robot = load_robot(m.robot)
    sc = m.scenarios[0]
    start = next(s for s in m.starts if s.name == sc.start)
    goal = next(g for g in m.goals if g.name == sc.goal)
    nav = make_navigator("bbfh", robot)
    return run_episode(
        m,
        robot,
        start,
        goal,
        nav,
        SimConfig(seed=seed),
        EpisodeConfig(max_time_s=300.0),
        pose_source=pose_source,  # type: ignore[arg-type]
    )


@pytest.mark.parametrize("map_name", ["autolab16", "u_trap"])
def test_navigating_on_the_estimate_reaches_the_goal(map_name: str) -> None:
    res = _episode(map_name, "estimate")
    assert res.success and res.collisions == 0
    # Measured (seed 0): autolab16 0.085 m / 0.33°, u_trap 0.092 m / 0.26°.
    assert 0.0 < res.pose_rmse_m < 0.3
    assert 0.0 < res.heading_rmse_deg < 2.0
    out = res.to_json()
    assert out["pose"] == "estimate"
    assert {"pose_rmse_m", "heading_rmse_deg", "success", "collisions"} <= set(out)


def test_truth_reports_zero_pose_error() -> None:
    res = _episode("autolab16", "truth")
    assert res.success
    out = res.to_json()
    assert out["pose"] == "truth" and out["pose_rmse_m"] == 0.0 and out["heading_rmse_deg"] == 0.0


def test_the_navigator_sees_the_estimate_and_the_truth_is_kept_apart() -> None:
    m = load_map(MAPS / "autolab16.json")
    robot = load_robot(m.robot)
    start = Pose2D(m.starts[0].x_m, m.starts[0].y_m, m.starts[0].heading_rad)
    sim = Simulator(m, robot, start, SimConfig(seed=0))
    nav = make_navigator("bbfh", robot)
    nav.reset(m)
    loc = make_onboard_localisation(m, robot, start, np.random.default_rng(0))
    loop = ControlLoop(sim, nav, (m.goals[0].x_m, m.goals[0].y_m), 0.1, loc)
    imu_before = loc.sensors.params.imu.rate_hz
    cycles = [loop.cycle(Command(0.3, 0.2)) for _ in range(30)]
    last = cycles[-1]
    assert last.estimate is not None and imu_before == 50.0
    # What the navigator saw is the estimate of the cycle before, never the simulator's pose.
    assert last.observation.pose == cycles[-2].estimate.pose  # type: ignore[union-attr]
    assert last.observation.pose != cycles[-2].true_pose
    err = last.estimate.pose.distance_to(last.true_pose.x_m, last.true_pose.y_m)
    assert err < 0.2
    heading_err = abs(
        math.remainder(last.estimate.pose.heading_rad - last.true_pose.heading_rad, math.tau)
    )
    assert heading_err < math.radians(3.0)
    assert sim.time_s == pytest.approx(3.0)


def test_unknown_pose_source_is_refused() -> None:
    with pytest.raises(ValueError, match="pose_source"):
        _episode("autolab16", "gps")


def test_position_covariance_stays_symmetric_positive_definite_in_the_loop() -> None:
    m = load_map(MAPS / "u_trap.json")
    robot = load_robot(m.robot)
    start = Pose2D(m.starts[0].x_m, m.starts[0].y_m, m.starts[0].heading_rad)
    sim = Simulator(m, robot, start, SimConfig(seed=1))
    nav = make_navigator("bbfh", robot)
    nav.reset(m)
    loc = make_onboard_localisation(m, robot, start, np.random.default_rng(1))
    loop = ControlLoop(sim, nav, (m.goals[0].x_m, m.goals[0].y_m), 0.1, loc)
    for k in range(100):
        est = loop.cycle(Command(0.4, 0.3 if k % 40 < 20 else -0.3)).estimate
        assert est is not None
        P = np.array(est.position_cov_m2)
        assert np.allclose(P, P.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(P) > 0.0)
        assert est.yaw_var_rad2 > 0.0
