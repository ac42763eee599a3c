"""Robot descriptions as data: footprint, drive kind, limits and sonar ring.

Each robot is a JSON file beside this module (``p3at.json``, ``car.json``) loaded into a
frozen :class:`RobotSpec`. Sonar mounts are in the robot frame (x forward, y left, heading
counter-clockwise from +x); the JSON keeps millimetres and degrees as the vendor tables do,
the dataclass holds SI.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

DriveKind = Literal["skid", "ackermann"]

__all__ = ["DriveKind", "RobotSpec", "SonarMount", "load_robot", "robot_names"]


@dataclass(frozen=True, slots=True)
class SonarMount:
    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """Geometry and limits of one robot kind.

    ``reference`` is the point the pose refers to: the body centre for the P3-AT, the rear
    axle for the car (bicycle model), and ``body_offset_m`` is how far the body centre lies
    ahead of it.
    """

    name: str
    drive: DriveKind
    length_m: float
    width_m: float
    body_offset_m: float
    max_speed_mps: float
    cruise_speed_mps: float
    max_turn_rate_radps: float
    max_accel_mps2: float
    wheelbase_m: float
    max_steering_rad: float
    track_m: float
    wheel_radius_m: float
    mass_kg: float
    sonars: tuple[SonarMount, ...]
    sonar_min_range_m: float
    sonar_max_range_m: float
    sonar_cone_rad: float
    rear_sonars: tuple[int, ...]
    source: str

    @property
    def radius_m(self) -> float:
        """Radius of the circle that circumscribes the footprint about its centre."""
        return 0.5 * math.hypot(self.length_m, self.width_m)

    @property
    def half_width_m(self) -> float:
        return 0.5 * self.width_m


def robot_names() -> list[str]:
    base = resources.files(__package__)
    return sorted(p.name.removesuffix(".json") for p in base.iterdir() if p.name.endswith(".json"))


def load_robot(name_or_path: str | Path) -> RobotSpec:
    """Load a robot by built-in name (``p3at``, ``car``) or from a JSON file path."""
    path = Path(name_or_path)
    if path.suffix == ".json" and path.exists():
        text = path.read_text()
    else:
        names = robot_names()
        if str(name_or_path) not in names:
            raise ValueError(
                f"unknown robot {name_or_path!r}: choose one of {', '.join(names)} "
                "or give the path of a robot JSON file"
            )
        text = (resources.files(__package__) / f"{name_or_path}.json").read_text()
    data = json.loads(text)
    sonars = tuple(
        SonarMount(s["x_mm"] / 1000.0, s["y_mm"] / 1000.0, math.radians(s["heading_deg"]))
        for s in data["sonars"]
    )
    return RobotSpec(
        name=data["name"],
        drive=data["drive"],
        length_m=data["length_m"],
        width_m=data["width_m"],
        body_offset_m=data.get("body_offset_m", 0.0),
        max_speed_mps=data["max_speed_mps"],
        cruise_speed_mps=data["cruise_speed_mps"],
        max_turn_rate_radps=math.radians(data["max_turn_rate_deg_s"]),
        max_accel_mps2=data["max_accel_mps2"],
        wheelbase_m=data.get("wheelbase_m", 0.0),
        max_steering_rad=math.radians(data.get("max_steering_deg", 0.0)),
        track_m=data.get("track_m", 0.0),
        wheel_radius_m=data.get("wheel_radius_m", 0.11),
        mass_kg=data.get("mass_kg", 12.0),
        sonars=sonars,
        sonar_min_range_m=data["sonar_min_range_m"],
        sonar_max_range_m=data["sonar_max_range_m"],
        sonar_cone_rad=math.radians(data["sonar_cone_deg"]),
        rear_sonars=tuple(data.get("rear_sonars", [])),
        source=data["source"],
    )
