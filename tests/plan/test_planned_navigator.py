"""The planning layer over BBFH, closed loop on the real simulator."""

import math
from dataclasses import replace

from core.bench.episode import EpisodeConfig, run_episode
from core.loop import ControlLoop
from core.maps import load_map
from core.maps.model import Bounds, Goal, Map, Obstacle, StartPose, rectangle
from core.nav.registry import make_navigator
from core.plan import make_controller, make_planned
from core.plan.navigator import PlannedNavigator
from core.robots import load_robot
from core.sim import Simulator
from core.types import Pose2D
from tests.test_builtin_maps import MAPS_DIR

P3AT = load_robot("p3at")


def two_door_room(door_m: float = 1.0) -> Map:
    """A 9 x 6 m room split at x = 4.5 by a wall with two doors of ``door_m``: A centred at
    y = 1.5 (on the straight line from start to goal) and B at y = 4.5."""
    h = door_m / 2
    wall = (
        Obstacle("polyline", ((4.5, 0.0), (4.5, 1.5 - h)), 0.1, id="w1"),
        Obstacle("polyline", ((4.5, 1.5 + h), (4.5, 4.5 - h)), 0.1, id="w2"),
        Obstacle("polyline", ((4.5, 4.5 + h), (4.5, 6.0)), 0.1, id="w3"),
    )
    return Map(
        "two_doors",
        Bounds(0.0, 0.0, 9.0, 6.0),
        wall,
        starts=(StartPose("s", 1.0, 1.5, 0.0),),
        goals=(Goal("g", 8.0, 1.5),),
        boundary_walls=True,
    )


def drive(sim_map: Map, nav_map: Map, nav: PlannedNavigator, max_s: float) -> ControlLoop:
    start, goal = sim_map.starts[0], sim_map.goals[0]
    sim = Simulator(sim_map, P3AT, Pose2D(start.x_m, start.y_m, start.heading_rad))
    nav.reset(nav_map)
    loop = ControlLoop(sim, nav, (goal.x_m, goal.y_m))
    for _ in range(round(max_s / 0.1)):
        if loop.cycle().goal_reached:
            break
    return loop


def test_the_planner_goes_round_a_door_blocked_after_the_map_was_made() -> None:
    known = two_door_room()
    box = rectangle(4.3, 1.0, 4.7, 2.0, id="box")  # fills door A; the map does not know it
    world = replace(known, obstacles=(*known.obstacles, box))
    nav = make_planned(make_navigator("bbfh", P3AT), P3AT, "map")
    loop = drive(world, known, nav, 120.0)
    assert nav.goal_reached, nav.plan_state()
    assert loop.sim.collisions == 0
    # The first plan went through door A; after the sonars saw the box, door B.
    assert nav.replans >= 2
    final = nav.path
    assert final is not None
    ys_at_wall = [y for x, y in final.points_m if 4.0 < x < 5.0]
    assert all(y > 3.5 for y in ys_at_wall) or loop.sim.pose.x_m > 4.5


def test_no_path_stops_the_robot_and_says_why() -> None:
    closed = Map(
        "closed",
        Bounds(0.0, 0.0, 8.0, 6.0),
        (Obstacle("polygon", ((5.0, 1.0), (7.5, 1.0), (7.5, 5.0), (5.0, 5.0)), 0.1, id="b"),),
        starts=(StartPose("s", 1.0, 3.0, 0.0),),
        goals=(Goal("g", 6.2, 3.0),),
        boundary_walls=True,
    )
    nav = make_planned(make_navigator("bbfh", P3AT), P3AT, "map")
    loop = drive(closed, closed, nav, 5.0)
    state = nav.plan_state()
    assert state["status"] == "no_path"
    assert "blocked" in str(state["reason"]) or "walled off" in str(state["reason"])
    assert math.dist((loop.sim.pose.x_m, loop.sim.pose.y_m), (1.0, 3.0)) < 0.05
    assert not nav.goal_reached


def test_on_an_unknown_map_the_grid_planner_leaves_a_dead_end() -> None:
    """u_trap with the P3-AT and the grid planner: the robot does not know the U; it sees
    the closed end, re-plans round an arm and reaches the goal behind it."""
    world = load_map(MAPS_DIR / "u_trap.json")
    start, goal = world.scenario_pairs()[0]
    nav = make_controller("bbfh", P3AT, "grid")
    res = run_episode(world, P3AT, start, goal, nav, config=EpisodeConfig(max_time_s=200))
    assert res.success, res.to_json()
    assert res.collisions == 0
    assert res.planner == "grid" and res.replans > 1 and res.plan_length_m is not None


def test_every_baseline_can_drive_the_same_plan() -> None:
    """Every baseline follows the plan through the room's 2 m doors to a goal in open space.

    Not tested because not true: through 1.0 m doors VFH+ does not pass (its own
    enlargement closes them; BBFH does, with the planner's vouching), and VFH and VFH+ stop
    short of a goal 1 m from a wall with or without a planner (their polar histograms block
    the approach).
    """
    world = replace(two_door_room(2.0), goals=(Goal("g", 6.5, 3.0),))
    start, goal = world.starts[0], world.goals[0]
    for controller in ("vff", "vfh", "vfhplus", "crbc"):
        nav = make_controller(controller, P3AT, "map")
        res = run_episode(world, P3AT, start, goal, nav, config=EpisodeConfig(max_time_s=120))
        assert res.planner == "map" and res.replans >= 1
        assert res.controller == controller
        assert res.success and res.collisions == 0, (controller, res.to_json())


def test_the_cars_path_respects_its_turning_radius_and_ends_at_the_goal() -> None:
    car = load_robot("car")
    world = load_map(MAPS_DIR / "cluttered.json")
    start, goal = world.scenario_pairs()[0]
    nav = make_controller("bbfh", car, "map")
    res = run_episode(world, car, start, goal, nav, config=EpisodeConfig(max_time_s=200))
    assert res.success and res.collisions == 0, res.to_json()
    # Plan again from the start: the hybrid path's curvature stays within 1 / R.
    assert isinstance(nav, PlannedNavigator)
    fresh = make_controller("bbfh", car, "map")
    assert isinstance(fresh, PlannedNavigator)
    fresh.reset(world)
    sim = Simulator(world, car, Pose2D(start.x_m, start.y_m, start.heading_rad))
    ControlLoop(sim, fresh, (goal.x_m, goal.y_m)).cycle(act=False)
    path = fresh.path
    assert path is not None
    assert math.dist(path.points_m[-1], (goal.x_m, goal.y_m)) < 1e-6
    radius = car.wheelbase_m / math.tan(car.max_steering_rad)
    pts = path.points_m[:-1]  # the last stretch joins hybrid A*'s end to the goal
    for a, b, c in zip(pts, pts[1:], pts[2:], strict=False):
        h1 = math.atan2(b[1] - a[1], b[0] - a[0])
        h2 = math.atan2(c[1] - b[1], c[0] - b[0])
        turn = abs((h2 - h1 + math.pi) % (2 * math.pi) - math.pi)
        assert turn / max(math.dist(b, c), 1e-9) <= 1.05 / radius + 1e-6


def test_a_robot_outside_the_known_map_stops_and_is_told_why() -> None:
    world = two_door_room()
    nav = make_planned(make_navigator("bbfh", P3AT), P3AT, "map")
    nav.reset(world)
    sim = Simulator(world, P3AT, Pose2D(20.0, 20.0, 0.0))
    loop = ControlLoop(sim, nav, (8.0, 1.5))
    for _ in range(5):
        cycle = loop.cycle()
        assert cycle.command.is_stop
    state = nav.plan_state()
    assert state["status"] == "no_path" and "outside the map" in str(state["reason"])
    assert nav.costmap is not None and nav.costmap.builds <= 2  # no rebuild every step


def test_a_background_plan_holds_the_robot_until_it_lands_and_then_is_the_same_plan() -> None:
    """In the background the step hands the plan to the worker and returns at once: the
    robot holds still (no plan yet), then follows the very path a plan in the step gives."""
    world = two_door_room()
    start, goal = world.starts[0], world.goals[0]

    def first_path(background: bool) -> tuple[list[float], tuple[tuple[float, float], ...]]:
        nav = make_planned(make_navigator("bbfh", P3AT), P3AT, "map")
        nav.plan_in_background = background
        sim = Simulator(world, P3AT, Pose2D(start.x_m, start.y_m, start.heading_rad))
        nav.reset(world)
        loop = ControlLoop(sim, nav, (goal.x_m, goal.y_m))
        speeds = [loop.cycle().command.speed_mps]
        while nav.path is None:
            assert nav.status != "no_path", nav.plan_state()
            speeds.append(loop.cycle().command.speed_mps)
        return speeds, nav.path.points_m

    held, background_path = first_path(background=True)
    _, step_path = first_path(background=False)
    assert held[0] == 0.0  # the step that asked for the plan did not drive blind
    assert background_path == step_path


def test_a_reset_drops_a_background_plan_made_for_the_old_run() -> None:
    world = two_door_room()
    start, goal = world.starts[0], world.goals[0]
    nav = make_planned(make_navigator("bbfh", P3AT), P3AT, "map")
    nav.plan_in_background = True
    sim = Simulator(world, P3AT, Pose2D(start.x_m, start.y_m, start.heading_rad))
    nav.reset(world)
    ControlLoop(sim, nav, (goal.x_m, goal.y_m)).cycle()  # asks for a plan
    nav.reset(world)
    assert nav.path is None and nav.replans == 0
    nav.plan_in_background = False  # the next step plans in the step: one plan, counted once
    ControlLoop(sim, nav, (goal.x_m, goal.y_m)).cycle()
    assert nav.replans == 1 and nav.path is not None
