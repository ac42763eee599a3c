"""The four neuro-fuzzy behaviours and the low-level steering (thesis 3.3.3-3.3.4).

Each behaviour turns sector forces (and the goal) into a desired heading change
``turn_deg`` (counter-clockwise positive) and a speed factor in [0, 1]. Goal seeking is
also the low-level steering controller: a sub-goal is set ``subgoal_distance_m`` ahead at
heading + turn, and goal seeking steers to it, clamped to the maximum steering angle.
Degrees are kept here because the networks' memberships are in degrees (``*_deg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from core.fuzzy import Rule, TSNetwork, load_network
from core.nav.sectors import SectorForces
from core.types import FloatArray

GOAL_SEEKING = 2
OBSTACLE_AVOIDANCE = 0
WALL_FOLLOWING_LEFT = 1
WALL_FOLLOWING_RIGHT = -1

MODE_NAMES = {
    GOAL_SEEKING: "goal_seeking",
    OBSTACLE_AVOIDANCE: "obstacle_avoidance",
    WALL_FOLLOWING_LEFT: "wall_following_left",
    WALL_FOLLOWING_RIGHT: "wall_following_right",
}
MODE_BY_NAME = {v: k for k, v in MODE_NAMES.items()}


@dataclass(frozen=True, slots=True)
class BehaviourOutput:
    turn_deg: float
    speed_factor: float


def wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


class Behaviours:
    """The networks of one navigator, loaded from their JSON files."""

    def __init__(self, files: dict[str, Path]) -> None:
        self.goal_seeking: TSNetwork = load_network(files["goal_seeking"])
        self.goal_seeking_fr: TSNetwork = load_network(files["goal_seeking_fr"])
        self.obstacle_avoidance: TSNetwork = load_network(files["obstacle_avoidance"])
        self.wall_following_left: TSNetwork = load_network(files["wall_following_left"])
        self.wall_following_right: TSNetwork = load_network(files["wall_following_right"])
        self.arbiter: TSNetwork = load_network(files["arbiter"])
        # The arbiter's rules again with one-hot consequents (wall right, avoid, wall left,
        # goal): one fast evaluation gives each mode's summed normalised firing.
        self._votes = TSNetwork(
            "arbiter_votes",
            self.arbiter.inputs,
            ["wall_following_right", "obstacle_avoidance", "wall_following_left", "goal_seeking"],
            [
                Rule(r.antecedent, _one_hot(round(r.consequent[0]) + 1, 4), label=r.label)
                for r in self.arbiter.rules
            ],
        )

    def steer(self, turn_deg: float, max_steering_deg: float) -> float:
        """Low-level steering: goal seeking toward a sub-goal at heading + turn.

        The sub-goal lies on the ray at heading + turn from the robot, so the heading
        error it presents is exactly ``-turn_deg`` (wrapped).
        """
        (steering,) = self.goal_seeking.evaluate_one((wrap_deg(-turn_deg),))
        return max(-max_steering_deg, min(max_steering_deg, steering))

    def goal_seek(self, heading_error_deg: float) -> BehaviourOutput:
        return BehaviourOutput(turn_deg=-heading_error_deg, speed_factor=1.0)

    def goal_seek_fr(self, heading_error_deg: float) -> tuple[float, float]:
        """Forward-and-reverse goal seeking: (steering_deg, direction in [-1, 1])."""
        steering, direction = self.goal_seeking_fr.evaluate_one((heading_error_deg,))
        return steering, direction

    def avoid(self, forces: SectorForces, side_margin: float) -> BehaviourOutput | None:
        """Obstacle avoidance; ``None`` when both front sides are too alike to choose.

        Turn away from the more loaded front side: (WN + NW) against (EN + NE).
        """
        left, right = forces.left_front, forces.right_front
        if abs(left - right) <= side_margin:
            return None
        return self.avoid_toward(forces, -1.0 if left > right else 1.0)

    def avoid_toward(self, forces: SectorForces, sign: float) -> BehaviourOutput:
        """Obstacle avoidance turning to the given side (+1 left, -1 right)."""
        turn, speed_out = self.obstacle_avoidance.evaluate_one((forces.north,))
        return BehaviourOutput(turn_deg=sign * turn, speed_factor=(speed_out + 1.0) / 2.0)

    def follow_wall(self, forces: SectorForces, left: bool) -> BehaviourOutput:
        if left:
            side = forces.west + forces.north_west
            (turn,) = self.wall_following_left.evaluate_one((side, forces.north))
        else:
            side = forces.east + forces.north_east
            (turn,) = self.wall_following_right.evaluate_one((side, forces.north))
        return BehaviourOutput(turn_deg=turn, speed_factor=1.0)

    def arbitrate(
        self, forces: SectorForces, heading_error_deg: float, decision: str
    ) -> tuple[int, float]:
        """Pick a mode; returns (mode, the arbiter network's raw output).

        ``decision == "round"`` rounds the network's output as the thesis's listings did;
        ``"argmax"`` picks the mode whose rules fire most in total.
        """
        votes = self._votes.evaluate_one(
            (forces.north, forces.west, forces.east, heading_error_deg)
        )
        raw = -votes[0] + votes[2] + 2.0 * votes[3]
        if decision == "round":
            mode = int(max(-1, min(2, math.floor(raw + 0.5))))
        else:
            mode = max(range(4), key=lambda i: votes[i]) - 1
        return mode, raw

    def arbiter_firing(self, forces: SectorForces, heading_error_deg: float) -> FloatArray:
        """Normalised firing of each of the 81 arbiter rules (for explanations)."""
        _, firing = self.arbiter.firing((forces.north, forces.west, forces.east, heading_error_deg))
        return firing


def _one_hot(index: int, size: int) -> tuple[float, ...]:
    return tuple(1.0 if i == index else 0.0 for i in range(size))
