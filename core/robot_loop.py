"""One episode on a robot backend (a real or emulated P3-AT), paced by the robot's packets.

The same cycle as :mod:`core.loop`: read the newest reading, navigate, send. Odometry starts
at zero when the link opens, so the world pose is ``T_world_start * T_start_robot``: the
start pose given by the caller composed with the odometry. The loop stops the robot when
the goal is reached, when ``max_time_s`` passes, and on any exit (the backend's own
safety also stops it on a lost link or missing packets).
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from typing import Protocol

from core.bench.episode import steering_measure
from core.nav.base import Navigator
from core.robots import RobotSpec
from core.types import Command, Observation, Pose2D


class RobotReadingLike(Protocol):
    @property
    def odometry(self) -> Pose2D: ...

    @property
    def stalled(self) -> bool: ...

    def to_observation(
        self, goal_xy_m: tuple[float, float] | None, pose: Pose2D | None = None
    ) -> Observation: ...


class RobotBackend(Protocol):
    def read(self) -> RobotReadingLike: ...

    def wait_next(self, timeout_s: float) -> bool: ...

    def send(self, command: Command) -> bool: ...

    def stop(self, reason: str = ...) -> None: ...


@dataclass(frozen=True, slots=True)
class RobotRunResult:
    success: bool
    time_s: float
    steps: int
    path_length_m: float
    final_distance_m: float
    stalls: int
    steer_variation_rad: float
    control_power: float
    step_time_us: dict[str, float]
    stop_reason: str


def world_pose(start: Pose2D, odometry: Pose2D) -> Pose2D:
    """T_world_robot = T_world_start * T_start_robot."""
    c, s = math.cos(start.heading_rad), math.sin(start.heading_rad)
    return Pose2D(
        start.x_m + c * odometry.x_m - s * odometry.y_m,
        start.y_m + s * odometry.x_m + c * odometry.y_m,
        start.heading_rad + odometry.heading_rad,
    )


def run_on_robot(
    robot: RobotBackend,
    spec: RobotSpec,
    navigator: Navigator,
    start: Pose2D,
    goal_xy_m: tuple[float, float],
    max_time_s: float,
    packet_timeout_s: float = 0.3,
) -> RobotRunResult:
    navigator.reset(None)
    t0 = time.monotonic()
    steps = stalls = 0
    path = 0.0
    was_stalled = False
    prev: Pose2D | None = None
    step_us: list[float] = []
    steer_var = power = 0.0
    last_steer: float | None = None
    last_t = t0
    reason = "time limit"
    pose = start
    try:
        while time.monotonic() - t0 < max_time_s:
            robot.wait_next(packet_timeout_s)
            reading = robot.read()
            pose = world_pose(start, reading.odometry)
            if prev is not None:
                path += math.hypot(pose.x_m - prev.x_m, pose.y_m - prev.y_m)
            prev = pose
            if reading.stalled and not was_stalled:
                stalls += 1
            was_stalled = reading.stalled
            ts = time.perf_counter_ns()
            command = navigator.step(reading.to_observation(goal_xy_m, pose))
            step_us.append((time.perf_counter_ns() - ts) / 1000.0)
            if navigator.goal_reached:
                reason = "goal reached"
                break
            robot.send(command)
            steps += 1
            now = time.monotonic()
            steer, steer_norm = steering_measure(command, spec)
            u_v = command.speed_mps / spec.cruise_speed_mps
            power += (u_v * u_v + steer_norm * steer_norm) * (now - last_t)
            last_t = now
            if last_steer is not None:
                steer_var += abs(steer - last_steer)
            last_steer = steer
    finally:
        robot.stop(reason)
    times = sorted(step_us) or [0.0]
    return RobotRunResult(
        success=navigator.goal_reached,
        time_s=time.monotonic() - t0,
        steps=steps,
        path_length_m=path,
        final_distance_m=math.hypot(goal_xy_m[0] - pose.x_m, goal_xy_m[1] - pose.y_m),
        stalls=stalls,
        steer_variation_rad=steer_var,
        control_power=power,
        step_time_us={
            "median": statistics.median(times),
            "p99": times[min(len(times) - 1, int(0.99 * len(times)))],
        },
        stop_reason=reason,
    )
