"""BBFH: behaviour-based control with force histograms (thesis ch. 3).

Per step: update the certainty grid with the fresh sonar readings at the current pose,
compute the sector forces of the active window, let the fuzzy arbiter pick a behaviour
(goal seeking, obstacle avoidance, wall following left/right), turn the behaviour's
heading change into a steering angle with goal seeking as the low-level controller,
apply the escape manoeuvre when trapped, and map steering and speed factor to a command
for the robot's drive (car: steering angle; skid-steer: yaw rate = gain x steering).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from core.maps.model import Map
from core.nav.base import NavigatorShell
from core.nav.behaviours import (
    GOAL_SEEKING,
    MODE_BY_NAME,
    MODE_NAMES,
    OBSTACLE_AVOIDANCE,
    WALL_FOLLOWING_LEFT,
    WALL_FOLLOWING_RIGHT,
    Behaviours,
    wrap_deg,
)
from core.nav.drive_command import steering_command
from core.nav.escape import EscapeMonitor
from core.nav.fallback import GridPlanner
from core.nav.grid import CertaintyGrid
from core.nav.params import BBFHParams, load_bbfh_params
from core.nav.sectors import ZERO_FORCES, SectorForceCalculator, SectorForces
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.robots import RobotSpec
from core.types import Command, Observation, Pose2D


class BBFHNavigator(NavigatorShell):
    """The thesis's navigator behind the :class:`~core.nav.base.Navigator` interface."""

    name = "bbfh"

    def __init__(
        self, robot: RobotSpec, params: BBFHParams | None = None, params_path: Path | None = None
    ) -> None:
        self.robot = robot
        self.params = params or load_bbfh_params(params_path)
        self.grid = CertaintyGrid(self.params.grid)
        self.sectors = SectorForceCalculator(
            self.params.grid.active_cells, self.params.grid.cell_m, self.params.sectors
        )
        self.behaviours = Behaviours(self.params.behaviour_files)
        self.escape = EscapeMonitor(self.params.escape)
        self.planner = GridPlanner(self.params.planner)
        self.sonar_grid = SonarGridUpdater(
            SonarRing(robot), self.grid, self.params.range_median_window
        )
        half = math.radians(self.params.plan_trust_front_half_angle_deg)
        self._front_sonars = np.array(
            [i for i, m in enumerate(robot.sonars) if abs(m.heading_rad) <= half + 1e-9],
            dtype=np.intp,
        )
        n = len(robot.sonars)
        self._has_rear = bool(robot.rear_sonars) and n > max(robot.rear_sonars, default=-1)
        self.reset()

    # -- Navigator interface -------------------------------------------------------------
    def reset(self, world_map: Map | None = None) -> None:
        self._goal_reached = False
        self._locked_mode: int | None = None
        self.sonar_grid.reset()
        self.escape.reset()
        self.planner.reset()
        self._waypoint: tuple[float, float] | None = None
        self._forces: SectorForces = ZERO_FORCES
        self._mode = GOAL_SEEKING
        self._arbiter_raw = float(GOAL_SEEKING)
        self._turn_deg = 0.0
        self._speed_factor = 0.0
        self._steering_deg = 0.0
        self._heading_error_deg = 0.0
        self._goal_distance_m = math.inf
        self._command = Command.stop()
        self._reverse_drive = False
        self._oa_sign = 0.0
        self._trusting_plan = False

    def lock_behaviour(self, name: str | None) -> None:
        """Run one behaviour alone (as the thesis's figs 3.13-3.16 test them), or ``None``.

        While locked the arbiter's choice, the escape manoeuvre and the planner are
        bypassed; the grid and sector forces keep updating.
        """
        if name is None:
            self._locked_mode = None
            return
        if name not in MODE_BY_NAME:
            raise ValueError(
                f"unknown behaviour {name!r}: choose one of {', '.join(sorted(MODE_BY_NAME))}"
            )
        self._locked_mode = MODE_BY_NAME[name]

    @property
    def locked_behaviour(self) -> str | None:
        return None if self._locked_mode is None else MODE_NAMES[self._locked_mode]

    def behaviour_inputs(self) -> dict[str, dict[str, float]]:
        """What each behaviour network was (or would have been) fed at the last step, by
        the network's input names and in its units: the sector forces of that step and the
        heading error to the target (:func:`core.nav.behaviours.behaviour_inputs`). Recorded
        every cycle (``/nav/behaviour_inputs``), so demonstrations can train the networks."""
        return self.behaviours.named_inputs(self._forces, self._heading_error_deg)

    def explain(self) -> dict[str, object]:
        esc = self.escape.status()
        labels = [r.label for r in self.behaviours.arbiter.rules]
        weights = self.behaviours.arbiter_firing(self._forces, self._heading_error_deg)
        firing = {lab: round(float(w), 4) for lab, w in zip(labels, weights.ravel(), strict=True)}
        return {
            "controller": self.name,
            "forces": self._forces.as_dict(),
            "mode": MODE_NAMES.get(self._mode, str(self._mode)),
            "mode_value": self._mode,
            "locked_behaviour": self.locked_behaviour,
            "arbiter_output": self._arbiter_raw,
            "arbiter_firing": firing,
            "behaviour": {
                "turn_deg": self._turn_deg,
                "speed_factor": self._speed_factor,
                "steering_deg": self._steering_deg,
                "reverse_drive": self._reverse_drive,
                "trusting_plan": self._trusting_plan,
            },
            "heading_error_deg": self._heading_error_deg,
            # What each network (the arbiter too) was fed at the last step, by input name
            # and in its units: the tuning panel marks them on the membership plots.
            "inputs": self.behaviours.network_inputs(self._forces, self._heading_error_deg),
            "goal_distance_m": self._goal_distance_m,
            "goal_reached": self._goal_reached,
            "escape": {
                "state": esc.state,
                "trigger": esc.trigger,
                "count": esc.count,
                "steps_left": esc.steps_left,
                "wall_side": esc.wall_side,
                "triggers": dict(self.escape.trigger_counts),
            },
            "planner": {
                "active": self.planner.active,
                "waypoint": list(self._waypoint) if self._waypoint else None,
                "plans": self.planner.plans,
                "failures": self.planner.failures,
            },
            "grid_hits": self.sonar_grid.hits,
        }

    # -- internals ------------------------------------------------------------------------
    def _step(self, obs: Observation) -> Command:
        pose = obs.pose
        self.sonar_grid.update(obs)
        window = self.grid.active_window_view(pose.x_m, pose.y_m)
        forces = self.sectors.forces(window, pose.heading_rad)
        self._forces = forces
        if obs.goal_xy_m is None:
            return Command.stop()
        gx, gy = obs.goal_xy_m
        dist = math.hypot(gx - pose.x_m, gy - pose.y_m)
        self._goal_distance_m = dist
        if dist <= self.params.goal_tolerance_m:
            self._goal_reached = True
        if self._goal_reached:
            self._speed_factor = 0.0
            return Command.stop()
        if self._locked_mode is not None:
            return self._locked_step(forces, gx, gy, pose)
        self.escape.update(
            obs.time_s,
            pose.x_m,
            pose.y_m,
            dist,
            forces,
            abs(self._command.speed_mps) > 1e-3,
            planning=self.planner.active or obs.following_path,
            in_control=obs.in_control,
            vouched=obs.plan_clear,
        )
        tx, ty = self._target(obs.time_s, (pose.x_m, pose.y_m), (gx, gy), dist)
        bearing = math.atan2(ty - pose.y_m, tx - pose.x_m)
        herr = wrap_deg(math.degrees(pose.heading_rad - bearing))
        self._heading_error_deg = herr
        locked = "" if self.planner.active else self.escape.locked_wall_side
        mode, raw = self.behaviours.arbitrate(forces, herr, self.params.arbiter_decision)
        self._arbiter_raw = raw
        if locked and mode != OBSTACLE_AVOIDANCE:
            mode = WALL_FOLLOWING_LEFT if locked == "left" else WALL_FOLLOWING_RIGHT
        trusted = obs.plan_clear and mode != GOAL_SEEKING and self._front_clear(obs)
        if trusted:
            mode = GOAL_SEEKING
        if mode != OBSTACLE_AVOIDANCE:
            self._oa_sign = 0.0
        self._mode = mode
        self._trusting_plan = trusted

        reverse_drive = False
        if mode == GOAL_SEEKING:
            if self.params.reverse_goal_seeking and self._has_rear:
                steering, direction = self.behaviours.goal_seek_fr(herr)
                reverse_drive = direction < 0.0
                turn, speed = (-herr if not reverse_drive else 0.0), 1.0
                self._turn_deg = turn
                return self._finish(steering, speed, reverse_drive)
            out = self.behaviours.goal_seek(herr)
            turn, speed = out.turn_deg, out.speed_factor
            if trusted:
                speed *= self.params.plan_trust_speed_factor
        elif mode == OBSTACLE_AVOIDANCE:
            sign = self._avoidance_side(forces, herr)
            out = self.behaviours.avoid_toward(forces, sign)
            turn, speed = out.turn_deg, out.speed_factor
        else:
            wf = self.behaviours.follow_wall(forces, left=mode == WALL_FOLLOWING_LEFT)
            turn, speed = wf.turn_deg, wf.speed_factor
        self._turn_deg = wrap_deg(turn)
        steering = self.behaviours.steer(self._turn_deg, self.params.max_steering_deg)
        return self._finish(steering, speed, reverse_drive)

    def _front_clear(self, obs: Observation) -> bool:
        """No front sonar (within the trust half angle of ahead) nor, with a laser, a front
        laser beam reads closer than the guard: the planner's word is taken only while the
        robot's own sensors agree."""
        guard = self.params.plan_trust_front_guard_m
        ranges = obs.sonar_ranges_m
        front = self._front_sonars
        if front.size == 0 or ranges.shape[0] <= int(front.max()):
            return False
        if bool((ranges[front] < guard).any()):
            return False
        laser, angles = obs.laser_ranges_m, obs.laser_angles_rad
        if laser is not None and angles is not None:
            half = math.radians(self.params.plan_trust_front_half_angle_deg)
            ahead = np.abs(np.asarray(angles)) <= half
            if bool((np.asarray(laser)[ahead] < guard).any()):
                return False
        return True

    def _locked_step(self, forces: SectorForces, gx: float, gy: float, pose: Pose2D) -> Command:
        assert self._locked_mode is not None
        bearing = math.atan2(gy - pose.y_m, gx - pose.x_m)
        herr = wrap_deg(math.degrees(pose.heading_rad - bearing))
        self._heading_error_deg = herr
        self._mode = self._locked_mode
        self._arbiter_raw = float(self._locked_mode)
        if self._mode == GOAL_SEEKING:
            out = self.behaviours.goal_seek(herr)
        elif self._mode == OBSTACLE_AVOIDANCE:
            out = self.behaviours.avoid_toward(forces, self._avoidance_side(forces, herr))
        else:
            out = self.behaviours.follow_wall(forces, left=self._mode == WALL_FOLLOWING_LEFT)
        self._turn_deg = wrap_deg(out.turn_deg)
        steering = self.behaviours.steer(self._turn_deg, self.params.max_steering_deg)
        return self._finish(steering, out.speed_factor, False)

    def _target(
        self,
        time_s: float,
        xy_m: tuple[float, float],
        goal: tuple[float, float],
        goal_distance_m: float,
    ) -> tuple[float, float]:
        """The goal, or a waypoint of a plan on the grid while one is followed.

        A plan starts when the escape monitor begins following a wall out of a trap (a
        no-progress trigger); while it lasts, the wall-following lock is not used.
        """
        if not self.params.planner.enabled:
            return goal
        if (
            self.escape.state == "follow"
            and not self.planner.active
            and self.planner.may_start(time_s)
        ) and self.planner.start(self.grid, time_s, xy_m, goal):
            self.escape.hand_over(time_s, goal_distance_m)
        self._waypoint = self.planner.waypoint(self.grid, time_s, xy_m, goal)
        return self._waypoint if self._waypoint is not None else goal

    def _avoidance_side(self, forces: SectorForces, heading_error_deg: float) -> float:
        """Turn side for obstacle avoidance (+1 left, -1 right), kept for the episode.

        A new episode turns away from the more loaded front side, (WN + NW) against
        (EN + NE); when they differ by no more than ``oa_side_margin`` it turns toward the
        goal. During an episode the side flips only when the side it turns toward is
        ``oa_flip_ratio`` times more loaded than the other: without this memory the choice
        chatters in front of a symmetric wall and the robot drives straight into it.
        """
        left, right = forces.left_front, forces.right_front
        margin = self.params.oa_side_margin
        if self._oa_sign == 0.0:
            if abs(left - right) > margin:
                self._oa_sign = -1.0 if left > right else 1.0
            else:
                self._oa_sign = -1.0 if heading_error_deg > 0.0 else 1.0
        else:
            toward = left if self._oa_sign > 0.0 else right
            away = right if self._oa_sign > 0.0 else left
            if toward > self.params.oa_flip_ratio * away + margin:
                self._oa_sign = -self._oa_sign
        return self._oa_sign

    def _finish(self, steering_deg: float, speed_factor: float, reverse_drive: bool) -> Command:
        if self.escape.reversing:
            speed_factor, steering_deg = -speed_factor, -steering_deg
        elif reverse_drive:
            speed_factor = -speed_factor
        self._reverse_drive = reverse_drive
        self._speed_factor = speed_factor
        self._steering_deg = steering_deg
        return self.to_command(steering_deg, speed_factor)

    def to_command(self, steering_deg: float, speed_factor: float) -> Command:
        """Map the thesis's (steering, speed factor) to a command for this robot's drive."""
        return steering_command(self.robot, steering_deg, speed_factor, self.params.skid_turn_gain)
