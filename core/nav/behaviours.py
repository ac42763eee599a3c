"""The four neuro-fuzzy behaviours and the low-level steering (thesis 3.3.3-3.3.4).

Each behaviour turns sector forces (and the goal) into a desired heading change
``turn_deg`` (counter-clockwise positive) and a speed factor in [0, 1]. Goal seeking is
also the low-level steering controller: a sub-goal is set ``subgoal_distance_m`` ahead at
heading + turn, and goal seeking steers to it, clamped to the maximum steering angle.
Degrees are kept here because the networks' memberships are in degrees (``*_deg``).

:func:`behaviour_inputs` says exactly what each behaviour network is fed (the one place
the navigator, the recorder's ``/nav/behaviour_inputs`` channel and training from
demonstrations take it from); :meth:`Behaviours.replace` swaps one network for another of
the same inputs and outputs (a network learned from demonstrations, or edited live).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from core.fuzzy import Rule, TSNetwork, load_network
from core.nav.registry import BEHAVIOUR_NETWORKS, NETWORK_NAMES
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

__all__ = [
    "BEHAVIOUR_NETWORKS",
    "GOAL_SEEKING",
    "MODE_BY_NAME",
    "MODE_NAMES",
    "NETWORK_NAMES",
    "OBSTACLE_AVOIDANCE",
    "WALL_FOLLOWING_LEFT",
    "WALL_FOLLOWING_RIGHT",
    "BehaviourOutput",
    "Behaviours",
    "behaviour_inputs",
    "wall_inputs",
    "wrap_deg",
]


@dataclass(frozen=True, slots=True)
class BehaviourOutput:
    turn_deg: float
    speed_factor: float


def wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


def wall_inputs(forces: SectorForces, left: bool) -> tuple[float, float]:
    """Wall following's (side force, front force): West + North-West for the left wall,
    East + North-East for the right (as the thesis's Stage listing passes them), North."""
    if left:
        return forces.west + forces.north_west, forces.north
    return forces.east + forces.north_east, forces.north


def behaviour_inputs(
    forces: SectorForces, heading_error_deg: float
) -> dict[str, tuple[float, ...]]:
    """Each network's input vector (in its inputs' order) for these forces and heading error.

    Goal seeking (both kinds) sees the heading error to the target in degrees, obstacle
    avoidance the North force, wall following :func:`wall_inputs`, the arbiter (North,
    West, East, heading error).
    """
    return {
        "goal_seeking": (heading_error_deg,),
        "goal_seeking_fr": (heading_error_deg,),
        "obstacle_avoidance": (forces.north,),
        "wall_following_left": wall_inputs(forces, True),
        "wall_following_right": wall_inputs(forces, False),
        "arbiter": (forces.north, forces.west, forces.east, heading_error_deg),
    }


class Behaviours:
    """The networks of one navigator, loaded from their JSON files."""

    def __init__(self, files: dict[str, Path]) -> None:
        self.goal_seeking: TSNetwork = load_network(files["goal_seeking"])
        self.goal_seeking_fr: TSNetwork = load_network(files["goal_seeking_fr"])
        self.obstacle_avoidance: TSNetwork = load_network(files["obstacle_avoidance"])
        self.wall_following_left: TSNetwork = load_network(files["wall_following_left"])
        self.wall_following_right: TSNetwork = load_network(files["wall_following_right"])
        self.arbiter: TSNetwork = load_network(files["arbiter"])
        #: Where each network came from (a file path), updated by :meth:`replace`.
        self.sources: dict[str, str] = {name: str(files[name]) for name in NETWORK_NAMES}
        self._votes = _arbiter_votes(self.arbiter)

    def network(self, name: str) -> TSNetwork:
        """The network called ``name`` (one of :data:`NETWORK_NAMES`)."""
        if name not in NETWORK_NAMES:
            raise ValueError(f"unknown network {name!r}: choose one of {', '.join(NETWORK_NAMES)}")
        net: TSNetwork = getattr(self, name)
        return net

    def replace(self, name: str, net: TSNetwork, source: str = "") -> None:
        """Use ``net`` for ``name`` from now on; it must take the same inputs (names, in
        order) and give the same outputs as the network it replaces, because the navigator
        feeds it by position. ValueError saying what differs otherwise."""
        current = self.network(name)
        have = [v.name for v in net.inputs], list(net.outputs)
        want = [v.name for v in current.inputs], list(current.outputs)
        if have != want:
            raise ValueError(
                f"{name}: the network {net.name!r} takes inputs {have[0]} and gives outputs "
                f"{have[1]}; {name} needs inputs {want[0]} and outputs {want[1]}"
            )
        votes = _arbiter_votes(net) if name == "arbiter" else self._votes
        setattr(self, name, net)
        self._votes = votes
        self.sources[name] = source or f"<{net.name}>"

    def named_inputs(
        self, forces: SectorForces, heading_error_deg: float
    ) -> dict[str, dict[str, float]]:
        """:func:`behaviour_inputs` of the behaviour networks, keyed by each network's input
        names (``{"wall_following_left": {"side_force": .., "front_force": ..}, ...}``)."""
        vectors = behaviour_inputs(forces, heading_error_deg)
        out: dict[str, dict[str, float]] = {}
        for name in BEHAVIOUR_NETWORKS:
            variables = self.network(name).inputs
            out[name] = {v.name: float(x) for v, x in zip(variables, vectors[name], strict=True)}
        return out

    def network_inputs(
        self, forces: SectorForces, heading_error_deg: float
    ) -> dict[str, dict[str, float]]:
        """:meth:`named_inputs` with the arbiter's too: every network's inputs by name."""
        vectors = behaviour_inputs(forces, heading_error_deg)
        return {
            name: {
                v.name: float(x)
                for v, x in zip(self.network(name).inputs, vectors[name], strict=True)
            }
            for name in NETWORK_NAMES
        }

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
        net = self.wall_following_left if left else self.wall_following_right
        (turn,) = net.evaluate_one(wall_inputs(forces, left))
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


def _arbiter_votes(arbiter: TSNetwork) -> TSNetwork:
    """The arbiter's rules again with one-hot consequents (wall right, avoid, wall left,
    goal): one fast evaluation gives each mode's summed normalised firing."""
    return TSNetwork(
        "arbiter_votes",
        arbiter.inputs,
        ["wall_following_right", "obstacle_avoidance", "wall_following_left", "goal_seeking"],
        [
            Rule(r.antecedent, _one_hot(round(r.consequent[0]) + 1, 4), label=r.label)
            for r in arbiter.rules
        ],
    )


def _one_hot(index: int, size: int) -> tuple[float, ...]:
    return tuple(1.0 if i == index else 0.0 for i in range(size))
