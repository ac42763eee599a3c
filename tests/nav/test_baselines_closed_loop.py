"""Each baseline on small worlds with known answers, closed loop on the real simulator."""

import pytest

from core.bench.episode import EpisodeConfig, EpisodeResult, run_episode
from core.maps.model import Bounds, Goal, Map, StartPose, rectangle
from core.nav.astar import reference_path
from core.nav.registry import make_navigator
from core.robots import load_robot

BASELINES = ("vff", "vfh", "vfhplus", "crbc")
ROBOTS = ("p3at", "car")


def corridor() -> Map:
    """A 2.5 m wide walled corridor; the goal 7 m straight ahead."""
    return Map(
        "corridor",
        Bounds(-1.0, -1.25, 9.0, 1.25),
        starts=(StartPose("S", 0.0, 0.0, 0.0),),
        goals=(Goal("G", 7.0, 0.0),),
    )


def wall_ahead() -> Map:
    """A 3 m wall across the line to the goal, reaching 1 m south and 2 m north of it."""
    return Map(
        "wall_ahead",
        Bounds(-1.0, -4.0, 9.0, 4.0),
        obstacles=(rectangle(3.0, -1.0, 3.3, 2.0),),
        starts=(StartPose("S", 0.0, 0.0, 0.0),),
        goals=(Goal("G", 6.5, 0.0),),
    )


def doorway() -> Map:
    """A wall from side to side with a 1.6 m door (y in [-0.3, 1.3]) off the start's line."""
    return Map(
        "doorway",
        Bounds(-1.0, -3.0, 9.0, 3.0),
        obstacles=(rectangle(3.5, -3.0, 3.7, -0.3), rectangle(3.5, 1.3, 3.7, 3.0)),
        starts=(StartPose("S", 0.0, 0.0, 0.0),),
        goals=(Goal("G", 7.0, 0.5),),
    )


def run(world: Map, controller: str, robot_name: str) -> EpisodeResult:
    robot = load_robot(robot_name)
    start, goal = world.scenario_pairs()[0]
    nav = make_navigator(controller, robot)
    return run_episode(
        world, robot, start, goal, nav, config=EpisodeConfig(max_time_s=90.0, record=True)
    )


def y_where_x_in(result: EpisodeResult, x0_m: float, x1_m: float) -> list[float]:
    assert result.trace is not None
    return [y for x, y in zip(result.trace.x_m, result.trace.y_m, strict=True) if x0_m <= x <= x1_m]


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("controller", BASELINES)
def test_open_corridor_is_driven_straight(controller: str, robot_name: str) -> None:
    world = corridor()
    result = run(world, controller, robot_name)
    start, goal = world.scenario_pairs()[0]
    ref = reference_path(
        world, load_robot(robot_name), (start.x_m, start.y_m), (goal.x_m, goal.y_m)
    )
    assert ref is not None and ref.length_m == pytest.approx(7.0, abs=1e-9)
    assert result.success and result.collisions == 0
    # Stopping 0.3 m short of the goal, the robot drives at most 3 % more than the line.
    assert result.path_length_m <= 1.03 * ref.length_m
    assert max(abs(y) for y in y_where_x_in(result, 0.0, 7.0)) < 0.3


@pytest.mark.parametrize(
    ("controller", "robot_name"),
    [(c, r) for c in ("vff", "vfh", "vfhplus") for r in ROBOTS] + [("crbc", "p3at")],
)
def test_wall_dead_ahead_is_passed_round_its_short_end(controller: str, robot_name: str) -> None:
    result = run(wall_ahead(), controller, robot_name)
    assert result.success and result.collisions == 0
    beside = y_where_x_in(result, 3.0, 3.3)
    assert beside, "the robot never came level with the wall"
    assert max(beside) < -1.0, "the robot should pass south of the wall, its short side"


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("controller", BASELINES)
def test_doorway_is_threaded(controller: str, robot_name: str) -> None:
    result = run(doorway(), controller, robot_name)
    assert result.success and result.collisions == 0
    in_door = y_where_x_in(result, 3.5, 3.7)
    assert in_door and all(-0.3 < y < 1.3 for y in in_door)
