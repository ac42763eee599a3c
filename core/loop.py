"""The one control cycle (architecture.md): read, navigate, act, report.

``ControlLoop`` owns nothing but the wiring: a simulator (the only backend so far), a
navigator and the goal. Each :meth:`ControlLoop.cycle` reads the newest sonar scan and
pose, asks the navigator for a command (or takes an override: teleop, stop), sends it for
one control period and returns what happened as a :class:`Cycle`. Episodes, benchmarks
and the server all run this same cycle; none of them re-implements it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from core.nav.base import Navigator
from core.sim import Simulator
from core.types import Command, Observation, Pose2D


@dataclass(frozen=True, slots=True)
class Cycle:
    """One control cycle: what the navigator saw, what was sent, and how long it took."""

    observation: Observation
    command: Command
    nav_command: Command
    step_time_us: float
    true_pose: Pose2D
    goal_reached: bool


class ControlLoop:
    """Sense, decide and act at a fixed control period on a simulator."""

    def __init__(
        self,
        sim: Simulator,
        navigator: Navigator,
        goal_xy_m: tuple[float, float] | None,
        control_period_s: float = 0.1,
    ) -> None:
        if not (control_period_s > 0.0 and math.isfinite(control_period_s)):
            raise ValueError(f"control_period_s must be a positive number, got {control_period_s}")
        self.sim = sim
        self.navigator = navigator
        self.goal_xy_m = goal_xy_m
        self.control_period_s = control_period_s

    def observe(self) -> Observation:
        scan = self.sim.sense()
        return Observation(
            time_s=self.sim.time_s,
            pose=self.sim.pose,
            sonar_ranges_m=scan.ranges_m,
            sonar_fresh=scan.fresh,
            goal_xy_m=self.goal_xy_m,
            speed_mps=self.sim.speed_mps,
            turn_rate_radps=self.sim.turn_rate_radps,
        )

    def cycle(self, override: Command | None = None, act: bool = True) -> Cycle:
        """Run one cycle; ``override`` replaces the navigator's command (teleop, stop).

        The navigator always steps, so its grid keeps up while it is overridden. With
        ``act=False`` nothing is sent and time does not move (a goal check).
        """
        obs = self.observe()
        t0 = time.perf_counter_ns()
        nav_command = self.navigator.step(obs)
        step_us = (time.perf_counter_ns() - t0) / 1000.0
        reached = self.navigator.goal_reached
        command = override if override is not None else nav_command
        if reached and override is None:
            command = Command.stop()
        if act:
            self.sim.step(command, self.control_period_s)
        return Cycle(obs, command, nav_command, step_us, self.sim.pose, reached)
