import json
import math

import numpy as np
import pytest

from core.nav.base import Navigator
from core.nav.bbfh import BBFHNavigator
from core.nav.params import PARAMS_DIR, load_bbfh_params
from core.nav.registry import controller_names, make_navigator
from core.robots import load_robot
from core.types import Command, Observation, Pose2D


def obs(pose: Pose2D, ranges, goal=(5.0, 0.0), t=0.0, fresh=None) -> Observation:
    r = np.asarray(ranges, dtype=np.float64)
    f = np.ones(r.shape, dtype=bool) if fresh is None else np.asarray(fresh)
    return Observation(t, pose, r, f, goal)


@pytest.fixture
def nav() -> BBFHNavigator:
    return BBFHNavigator(load_robot("p3at"))


def test_implements_the_navigator_protocol(nav):
    assert isinstance(nav, Navigator)
    assert "bbfh" in controller_names()
    assert isinstance(make_navigator("bbfh", load_robot("car")), BBFHNavigator)
    with pytest.raises(ValueError, match="unknown controller 'nope'"):
        make_navigator("nope", load_robot("car"))


def test_open_space_drives_at_the_goal(nav):
    cmd = nav.step(obs(Pose2D(0.0, 0.0, 0.0), [5.0] * 16))
    assert cmd.speed_mps == pytest.approx(nav.robot.cruise_speed_mps)
    assert abs(cmd.turn_rate_radps) < 1e-6
    left = nav.step(obs(Pose2D(0.0, 0.0, 0.0), [5.0] * 16, goal=(0.0, 5.0), t=0.1))
    assert left.turn_rate_radps > 0.3  # goal to the left: turn counter-clockwise


def test_stops_at_the_goal_and_stays_stopped(nav):
    cmd = nav.step(obs(Pose2D(4.9, 0.1, 0.0), [5.0] * 16))
    assert cmd.is_stop and nav.goal_reached
    assert nav.step(obs(Pose2D(4.0, 0.0, 0.0), [5.0] * 16, t=0.1)).is_stop
    nav.reset()
    assert not nav.goal_reached


def test_no_goal_means_stop(nav):
    o = Observation(0.0, Pose2D(0, 0, 0), np.full(16, 5.0), np.ones(16, bool), None)
    assert nav.step(o).is_stop


def test_bad_input_stops_instead_of_raising(nav):
    assert nav.step(obs(Pose2D(math.nan, 0.0, 0.0), [5.0] * 16)) == Command.stop()
    assert nav.step(obs(Pose2D(0.0, 0.0, 0.0), [5.0] * 7)) == Command.stop()
    # And it recovers on good input.
    assert nav.step(obs(Pose2D(0.0, 0.0, 0.0), [5.0] * 16, t=0.2)).speed_mps > 0


def test_wall_ahead_slows_and_turns(nav):
    # Front sonars 1-6 see a wall 0.3 m ahead of them; repeated sweeps fill the grid.
    ranges = [5.0] * 16
    for i in (1, 2, 3, 4, 5, 6):
        ranges[i] = 0.3 / max(math.cos(nav.robot.sonars[i].heading_rad), 0.3)
    cmd = Command()
    for k in range(6):
        cmd = nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges, t=0.1 * k))
    ex = nav.explain()
    assert ex["mode"] == "obstacle_avoidance"
    assert cmd.speed_mps < 0.5 * nav.robot.cruise_speed_mps
    assert abs(cmd.turn_rate_radps) > 0.3


def test_explain_reports_forces_firing_mode_and_escape(nav):
    nav.step(obs(Pose2D(0.0, 0.0, 0.0), [1.0] + [5.0] * 15))
    ex = nav.explain()
    json.dumps(ex)  # plain data
    assert set(ex["forces"]) == {
        "north",
        "west",
        "east",
        "north_west",
        "north_east",
        "west_north",
        "east_north",
    }
    assert ex["forces"]["west"] > 0.0  # sonar 0 looks left
    assert len(ex["arbiter_firing"]) == 81
    assert sum(ex["arbiter_firing"].values()) == pytest.approx(1.0, abs=1e-3)
    assert ex["mode"] in {
        "goal_seeking",
        "obstacle_avoidance",
        "wall_following_left",
        "wall_following_right",
    }
    assert set(ex["escape"]) >= {"state", "trigger", "count", "steps_left", "wall_side"}


def test_partial_sweeps_update_only_fresh_sonars(nav):
    fresh = np.zeros(16, dtype=bool)
    fresh[3] = True
    ranges = [1.0] * 16
    nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges, fresh=fresh))
    assert nav.explain()["grid_hits"] == 1
    assert nav.grid.cells.sum() == 1.0


def test_thesis_grid_never_decrements():
    params = load_bbfh_params()
    from dataclasses import replace

    thesis = replace(params, grid=replace(params.grid, clear_decrement=0.0))
    nav = BBFHNavigator(load_robot("p3at"), thesis)
    ranges = [5.0] * 16
    ranges[3] = 1.0
    nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges))
    ranges[3] = 3.0  # the obstacle went away: a longer reading passes through its cell
    for k in range(5):
        nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges, t=0.1 * (k + 1)))
    row, col = nav.grid.cell_of(
        0.245 + 1.0 * math.cos(math.radians(10)), 0.027 + 1.0 * math.sin(math.radians(10))
    )
    assert nav.grid.cells[row, col] >= 1.0
    cleared = BBFHNavigator(load_robot("p3at"))
    ranges[3] = 1.0
    cleared.step(obs(Pose2D(0.0, 0.0, 0.0), ranges))
    ranges[3] = 3.0
    for k in range(5):
        cleared.step(obs(Pose2D(0.0, 0.0, 0.0), ranges, t=0.1 * (k + 1)))
    assert cleared.grid.cells[row, col] == 0.0


def test_parameter_files_say_where_their_numbers_come_from():
    for path in sorted(PARAMS_DIR.glob("*.json")):
        data = json.loads(path.read_text())
        assert len(data.get("comment", "")) > 40, path.name


def test_unknown_parameter_key_is_a_clear_error(tmp_path):
    data = json.loads((PARAMS_DIR / "bbfh.json").read_text())
    data["grid"]["cel_m"] = 0.1
    for name, rel in data["behaviours"].items():
        data["behaviours"][name] = str(PARAMS_DIR / rel)
    p = tmp_path / "bbfh.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="unknown keys \\['cel_m'\\]"):
        load_bbfh_params(p)


def test_a_locked_behaviour_runs_alone(nav):
    # A wall on the left, goal ahead: the arbiter would seek the goal; locked to
    # wall following on the left, the robot turns toward the wall it follows from afar.
    ranges = [5.0] * 16
    ranges[0] = 2.5
    nav.lock_behaviour("wall_following_left")
    cmd = nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges))
    ex = nav.explain()
    assert ex["mode"] == "wall_following_left" and ex["locked_behaviour"] == "wall_following_left"
    assert cmd.turn_rate_radps > 0.0
    nav.lock_behaviour("obstacle_avoidance")
    nav.step(obs(Pose2D(0.0, 0.0, 0.0), ranges, t=0.1))
    assert nav.explain()["mode"] == "obstacle_avoidance"
    nav.lock_behaviour(None)
    nav.step(obs(Pose2D(0.0, 0.0, 0.0), [5.0] * 16, t=0.2))
    assert nav.explain()["mode"] == "goal_seeking" and nav.explain()["locked_behaviour"] is None
    with pytest.raises(ValueError, match="unknown behaviour 'dance'"):
        nav.lock_behaviour("dance")
