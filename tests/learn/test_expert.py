"""The scripted experts drive from the true map; the learning benchmark runs end to end."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.bench.episode import EpisodeConfig, run_episode
from core.bench.learn_bench import LearnBenchConfig, learn_bench
from core.bench.runner import default_maps_dir
from core.learn import ExpertParams, ScriptedExpert, TrueGeometry, locked_bbfh, wall_distance_m
from core.maps import Goal, StartPose
from core.maps.loader import load_map
from core.robots import load_robot
from core.types import Pose2D


def _world(name: str):
    return load_map(default_maps_dir() / f"{name}.json")


class _Distances:
    def __init__(self, left: bool) -> None:
        self.left = left
        self.values: list[float | None] = []

    def on_start(self, loop) -> None:
        self.geometry = TrueGeometry(loop.sim.world_map)

    def on_cycle(self, loop, cycle) -> None:
        self.values.append(
            wall_distance_m(self.geometry, cycle.true_pose, loop.sim.robot, self.left, 2.5)
        )

    def on_end(self, loop, reason) -> None:
        pass


@pytest.mark.parametrize(("robot_name", "left"), [("car", True), ("p3at", True), ("car", False)])
def test_the_wall_follower_holds_its_distance(robot_name: str, left: bool) -> None:
    world = _world("parallel_walls")
    robot = load_robot(robot_name)
    behaviour = "wall_following_left" if left else "wall_following_right"
    expert = ScriptedExpert(behaviour)
    start = StartPose("S", -4.5, 0.4 if left else -0.4, 0.0)  # 0.75 m from the wall
    seen = _Distances(left)
    res = run_episode(
        world, robot, start, Goal("none", 1e4, 1e4), locked_bbfh(robot, behaviour), None,
        EpisodeConfig(max_time_s=18.0), observer=seen, driver=expert,
    )  # fmt: skip
    assert res.collisions == 0
    settled = [d for d in seen.values[60:] if d is not None]  # after 6 s
    assert len(settled) > 100
    target = ExpertParams().wall_distance_m
    assert max(abs(d - target) for d in settled) < 0.1
    assert res.path_length_m > 4.5  # it kept moving along the wall


def test_the_avoider_turns_away_and_slows_down() -> None:
    world = _world("parallel_walls")
    robot = load_robot("car")
    expert = ScriptedExpert("obstacle_avoidance")
    geometry = expert.geometry(world)
    far = expert.decide(geometry, Pose2D(-8.0, 0.0, 0.0), robot, None)
    assert far == (0.0, 1.0)  # nothing ahead: straight on at full speed
    # Facing the south wall's west end from close by, a little to the north of it.
    steering, speed = expert.decide(geometry, Pose2D(-5.8, -0.9, 0.0), robot, None)
    assert steering > 5.0 and speed < 1.0
    steering, _ = expert.decide(geometry, Pose2D(-5.8, 0.9, 0.0), robot, None)
    assert steering < -5.0  # mirrored


def test_the_goal_seeker_reaches_the_goal() -> None:
    world = _world("parallel_walls")
    robot = load_robot("p3at")
    res = run_episode(
        world, robot, StartPose("S", -8.0, 0.0, math.radians(120.0)), Goal("G", -6.0, 0.5),
        locked_bbfh(robot, "goal_seeking"), None, EpisodeConfig(max_time_s=20.0),
        driver=ScriptedExpert("goal_seeking"),
    )  # fmt: skip
    assert res.success and res.collisions == 0


def test_an_unknown_expert_is_refused() -> None:
    with pytest.raises(ValueError, match="no scripted expert for 'goal_seeking_fr'"):
        ScriptedExpert("goal_seeking_fr")


def test_the_learning_benchmark_runs_end_to_end(tmp_path: Path) -> None:
    config = LearnBenchConfig(
        worlds=("parallel_walls",), robots=("car",), demo_s=8.0, locked_s=8.0,
        max_time_s=20.0, workers=1,
    )  # fmt: skip
    doc = learn_bench(config, tmp_path)
    assert len(doc["demos"]) == 5 and doc["demo_s"] == pytest.approx(40.0)  # type: ignore[arg-type]
    assert Path(str(doc["learned_network"])).is_file()
    locked, whole = doc["locked"], doc["navigator"]
    assert isinstance(locked, dict) and isinstance(whole, dict)
    assert set(locked) == {"hand-tuned", "learned", "expert"}
    assert set(whole) == {"hand-tuned", "learned"}
    for entry in locked.values():
        assert entry["runs"] == 2 and entry["wall_distance_rmse_m"] is not None
    assert whole["hand-tuned"]["runs"] == 2
    training = doc["training"]
    assert isinstance(training, dict)
    held = training["rmse"]["held_out"]
    assert held["after"][0] < held["before"][0]
    assert sorted(p.name for p in tmp_path.glob("demo_*.mcap")) == sorted(
        str(d["file"])
        for d in doc["demos"]  # type: ignore[union-attr]
    )
