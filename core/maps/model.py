"""The in-memory map: bounds, obstacles, named starts and goals, access points.

All coordinates are world metres (x east, y north); headings are radians here and degrees
only in the JSON file (``heading_deg``). A map is immutable; editing returns a new map
(:meth:`Map.with_obstacles`, ...), so a running simulation never sees half an edit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

Point = tuple[float, float]
ObstacleKind = Literal["polygon", "polyline", "circle"]

__all__ = ["AccessPoint", "Bounds", "Goal", "Map", "Obstacle", "Point", "Scenario", "StartPose"]


@dataclass(frozen=True, slots=True)
class Bounds:
    xmin_m: float
    ymin_m: float
    xmax_m: float
    ymax_m: float

    @property
    def width_m(self) -> float:
        return self.xmax_m - self.xmin_m

    @property
    def height_m(self) -> float:
        return self.ymax_m - self.ymin_m

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.xmin_m <= x_m <= self.xmax_m and self.ymin_m <= y_m <= self.ymax_m


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A static obstacle.

    ``polygon``: a closed simple polygon (vertices in order, not repeated at the end).
    ``polyline``: an open wall of ``thickness_m`` through ``points``.
    ``circle``: a disc of ``radius_m`` centred on ``points[0]``.
    """

    kind: ObstacleKind
    points: tuple[Point, ...]
    thickness_m: float = 0.1
    radius_m: float = 0.0
    id: str = ""


@dataclass(frozen=True, slots=True)
class StartPose:
    name: str
    x_m: float
    y_m: float
    heading_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class Goal:
    name: str
    x_m: float
    y_m: float


@dataclass(frozen=True, slots=True)
class AccessPoint:
    """A WiFi access point for RSSI localisation (log-distance model)."""

    name: str
    x_m: float
    y_m: float
    p0_dbm: float = -25.0
    gamma: float = 2.0
    sigma_db: float = 3.0


@dataclass(frozen=True, slots=True)
class Scenario:
    """A start/goal pair to run, by name."""

    start: str
    goal: str


@dataclass(frozen=True, slots=True)
class Map:
    name: str
    bounds: Bounds
    obstacles: tuple[Obstacle, ...] = ()
    starts: tuple[StartPose, ...] = ()
    goals: tuple[Goal, ...] = ()
    access_points: tuple[AccessPoint, ...] = ()
    scenarios: tuple[Scenario, ...] = ()
    boundary_walls: bool = True
    robot: str = "p3at"
    description: str = ""
    source: str = ""
    extras: dict[str, object] = field(default_factory=dict, compare=False)

    def start(self, name: str) -> StartPose:
        for s in self.starts:
            if s.name == name:
                return s
        known = ", ".join(s.name for s in self.starts) or "none"
        raise KeyError(f"map {self.name!r} has no start named {name!r} (starts: {known})")

    def goal(self, name: str) -> Goal:
        for g in self.goals:
            if g.name == name:
                return g
        known = ", ".join(g.name for g in self.goals) or "none"
        raise KeyError(f"map {self.name!r} has no goal named {name!r} (goals: {known})")

    def scenario_pairs(self) -> list[tuple[StartPose, Goal]]:
        """The start/goal pairs to run: the listed scenarios, else every start with every goal."""
        if self.scenarios:
            return [(self.start(s.start), self.goal(s.goal)) for s in self.scenarios]
        return [(s, g) for s in self.starts for g in self.goals]

    def with_obstacles(self, obstacles: tuple[Obstacle, ...]) -> Map:
        return replace(self, obstacles=obstacles)

    def with_start(self, start: StartPose) -> Map:
        others = tuple(s for s in self.starts if s.name != start.name)
        return replace(self, starts=(start, *others))

    def with_goal(self, goal: Goal) -> Map:
        others = tuple(g for g in self.goals if g.name != goal.name)
        return replace(self, goals=(goal, *others))

    def with_access_point(self, ap: AccessPoint) -> Map:
        others = tuple(a for a in self.access_points if a.name != ap.name)
        return replace(self, access_points=(*others, ap))


def rectangle(x0_m: float, y0_m: float, x1_m: float, y1_m: float, id: str = "") -> Obstacle:
    """An axis-aligned rectangle as a polygon obstacle."""
    xa, xb = sorted((x0_m, x1_m))
    ya, yb = sorted((y0_m, y1_m))
    return Obstacle("polygon", ((xa, ya), (xb, ya), (xb, yb), (xa, yb)), id=id)


def heading_deg_to_rad(heading_deg: float) -> float:
    return math.radians(heading_deg)
