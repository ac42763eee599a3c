"""Planning on the certainty grid when trapped (core/nav/fallback.py)."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from core.bench.episode import EpisodeConfig, run_episode
from core.maps import load_map
from core.nav.bbfh import BBFHNavigator
from core.nav.fallback import GridPlanner, PlannerParams
from core.nav.grid import CertaintyGrid
from core.nav.params import load_bbfh_params
from core.robots import load_robot
from core.sim import SimConfig

MAPS = Path(__file__).resolve().parents[2] / "maps"


def _grid_with_wall() -> CertaintyGrid:
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    ys = np.linspace(-3.0, 3.0, 61)
    g.add_hits(np.full(ys.shape, 2.0), ys)  # a wall at x = 2 m from y = -3 to 3
    return g


def test_plan_goes_around_a_seen_wall():
    planner = GridPlanner(PlannerParams(inflate_m=0.3))
    g = _grid_with_wall()
    assert planner.start(g, 0.0, (0.0, 0.0), (4.0, 0.0))
    ys = [p[1] for p in planner.path_m]
    assert max(abs(y) for y in ys) > 3.0  # around an end of the wall
    wp = planner.waypoint(g, 0.1, (0.0, 0.0), (4.0, 0.0))
    assert wp is not None and np.hypot(*wp) < 2.0


def test_plan_is_dropped_when_the_way_is_straight():
    planner = GridPlanner(PlannerParams())
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    assert planner.start(g, 0.0, (0.0, 0.0), (4.0, 0.0))
    assert planner.waypoint(g, 0.1, (0.0, 0.0), (4.0, 0.0)) is None
    assert not planner.active


def test_no_path_when_enclosed():
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    g.add_hits(1.5 * np.cos(t), 1.5 * np.sin(t))
    planner = GridPlanner(PlannerParams())
    assert not planner.start(g, 0.0, (0.0, 0.0), (5.0, 0.0))
    assert planner.failures == 1 and not planner.may_start(1.0) and planner.may_start(3.5)


def test_bbfh_with_the_planner_gets_out_of_the_u_trap():
    m = load_map(MAPS / "u_trap.json")
    start, goal = m.scenario_pairs()[0]
    robot = load_robot("p3at")
    params = load_bbfh_params()
    nav = BBFHNavigator(robot, replace(params, planner=replace(params.planner, enabled=True)))
    res = run_episode(m, robot, start, goal, nav, SimConfig(seed=0), EpisodeConfig(max_time_s=300))
    assert res.success and res.collisions == 0
    planner = nav.explain()["planner"]
    assert isinstance(planner, dict) and planner["plans"] > planner["failures"] >= 0
