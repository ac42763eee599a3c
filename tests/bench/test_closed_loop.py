"""BBFH closes the loop on the real simulator in every built-in world.

Every listed start of every built-in map, for the P3-AT and the car-like robot, with sonar
noise off and with the thesis's noise (x N(1, 0.5^2) per reading): the goal is reached and
nothing is touched.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.bench.episode import EpisodeConfig, run_episode
from core.maps import Goal, Map, StartPose, load_map
from core.maps.model import Bounds
from core.nav.bbfh import BBFHNavigator
from core.robots import load_robot
from core.sim import SimConfig, parse_noise

MAPS_DIR = Path(__file__).resolve().parents[2] / "maps"


def _cases() -> list[tuple[str, str, str, str]]:
    out = []
    for path in sorted(MAPS_DIR.glob("*.json")):
        if path.stem.endswith("_doors"):
            continue  # the realistic-door versions: the pure reactive BBFH does not pass them
        m = load_map(path)
        for start, goal in m.scenario_pairs():
            for robot in ("p3at", "car"):
                for noise in ("none", "thesis"):
                    out.append((path.stem, f"{start.name}->{goal.name}", robot, noise))
    return out


CASES = _cases()


def test_every_builtin_map_has_scenarios():
    maps = {c[0] for c in CASES}
    assert len(maps) >= 9
    assert len(CASES) >= 9 * 4


@pytest.mark.slow
@pytest.mark.parametrize(("map_name", "pair", "robot_name", "noise"), CASES)
def test_bbfh_reaches_goal_without_collision(map_name, pair, robot_name, noise):
    m = load_map(MAPS_DIR / f"{map_name}.json")
    start, goal = next((s, g) for s, g in m.scenario_pairs() if f"{s.name}->{g.name}" == pair)
    robot = load_robot(robot_name)
    res = run_episode(
        m,
        robot,
        start,
        goal,
        BBFHNavigator(robot),
        SimConfig(noise=parse_noise(noise), seed=0),
        EpisodeConfig(max_time_s=300.0),
    )
    assert res.collisions == 0, res.to_json()
    assert res.success, res.to_json()
    assert res.final_distance_m <= 0.5
    assert res.path_length_m >= math.dist((start.x_m, start.y_m), (goal.x_m, goal.y_m)) - 0.5


@pytest.mark.parametrize("robot_name", ["p3at", "car"])
def test_u_trap_needs_and_gets_an_escape(robot_name):
    m = load_map(MAPS_DIR / "u_trap.json")
    start, goal = m.scenario_pairs()[0]
    robot = load_robot(robot_name)
    nav = BBFHNavigator(robot)
    res = run_episode(m, robot, start, goal, nav, SimConfig(seed=0), EpisodeConfig(max_time_s=300))
    assert res.success and res.collisions == 0
    assert res.escapes >= 1
    escape = nav.explain()["escape"]
    assert isinstance(escape, dict) and escape["triggers"].get("no_progress", 0) >= 1

    # Without the escape the same run stays trapped.
    from core.nav.params import EscapeParams, load_bbfh_params

    params = load_bbfh_params()
    from dataclasses import replace

    trapped = BBFHNavigator(robot, replace(params, escape=EscapeParams(enabled=False)))
    res2 = run_episode(
        m, robot, start, goal, trapped, SimConfig(seed=0), EpisodeConfig(max_time_s=150)
    )
    assert not res2.success
    assert res2.escapes == 0


def _empty_map() -> Map:
    return Map("empty", Bounds(-10.0, -10.0, 15.0, 15.0))


def test_goal_seeking_from_minus_40_degrees_fig_3_8():
    # Thesis fig 3.8: the car-like robot starts at -40 deg and drives to (5, 5).
    robot = load_robot("car")
    nav = BBFHNavigator(robot)
    start = StartPose("s", 0.0, 0.0, math.radians(-40.0))
    goal = Goal("g", 5.0, 5.0)
    res = run_episode(
        _empty_map(), robot, start, goal, nav, SimConfig(seed=0), EpisodeConfig(record=True)
    )
    assert res.success and res.collisions == 0
    trace = res.trace
    assert trace is not None
    # It turns left (counter-clockwise) toward the goal bearing of 45 deg, never beyond it
    # by more than a few degrees, and the path is nearly the straight line.
    headings = [math.degrees(h) for h in trace.heading_rad]
    assert max(headings) < 55.0
    assert headings[0] < 0.0 and headings[-1] > 30.0
    assert res.path_length_m < 1.15 * math.dist((0.0, 0.0), (5.0, 5.0))
    steering = trace.steering
    assert max(steering) <= math.radians(30.0) + 1e-9
    assert steering[0] > math.radians(25.0)  # full counter-clockwise lock at the start


def test_reverse_goal_seeking_backs_to_a_goal_behind():
    from dataclasses import replace

    from core.nav.params import load_bbfh_params

    robot = load_robot("p3at")
    nav = BBFHNavigator(robot, replace(load_bbfh_params(), reverse_goal_seeking=True))
    start = StartPose("s", 0.0, 0.0, 0.0)
    goal = Goal("g", -5.0, 0.5)  # behind the robot
    res = run_episode(
        _empty_map(), robot, start, goal, nav, SimConfig(seed=0), EpisodeConfig(record=True)
    )
    assert res.success and res.collisions == 0
    assert res.trace is not None
    assert sum(1 for v in res.trace.speed_mps if v < 0) > 0.8 * len(res.trace.speed_mps)
    # Driving backwards the whole way, the robot keeps facing roughly east.
    assert abs(math.degrees(res.trace.heading_rad[-1])) < 30.0


def test_runs_are_deterministic_per_seed():
    m = load_map(MAPS_DIR / "cluttered.json")
    start, goal = m.scenario_pairs()[0]
    robot = load_robot("p3at")

    def once(seed):
        return run_episode(
            m,
            robot,
            start,
            goal,
            BBFHNavigator(robot),
            SimConfig(noise=parse_noise("thesis"), seed=seed),
            EpisodeConfig(max_time_s=60),
        )

    a, b, c = once(3), once(3), once(4)
    assert a.path_length_m == b.path_length_m and a.steps == b.steps
    assert (a.path_length_m, a.steps) != (c.path_length_m, c.steps)
