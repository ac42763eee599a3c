"""Robot descriptions as data: footprint, drive kind, limits, sonar ring and laser.

Each robot is a JSON file beside this module (``p3at.json``, ``car.json``) loaded into a
frozen :class:`RobotSpec`. Sonar and laser mounts are in the robot frame (x forward, y left,
heading counter-clockwise from +x) about the pose's reference point; the JSON keeps
millimetres and degrees as the vendor tables do, the dataclass holds SI.

The optional ``"laser"`` object describes a 2D laser range finder (:class:`LaserSpec`):
``x_mm``, ``y_mm``, ``heading_deg`` (default 0: facing forward), ``fov_deg``, ``step_deg``,
``max_range_m``, ``sigma_mm`` (1σ range noise), ``resolution_mm`` (0: unquantised),
``scan_rate_hz``, ``model`` and a ``comment`` citing the source of the numbers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

DriveKind = Literal["skid", "ackermann"]

__all__ = ["DriveKind", "LaserSpec", "RobotSpec", "SonarMount", "load_robot", "robot_names"]

# Beams per scan are fov / step + 1; a ratio this close to a whole number counts as one.
_BEAM_COUNT_TOL = 1e-6


@dataclass(frozen=True, slots=True)
class SonarMount:
    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class LaserSpec:
    """A scanning 2D laser range finder and its mount (SI, robot frame).

    Beams are ``step_rad`` apart over ``fov_rad`` centred on the mount's heading: beam ``k``
    points at ``heading_rad - fov_rad / 2 + k * step_rad`` in the robot frame, ``k = 0`` on
    the right. A beam without an echo within ``max_range_m`` reads ``max_range_m``.
    ``noise_sigma_m`` is the 1σ statistical range error, ``resolution_m`` the step the
    ranges are reported in (0 = unquantised); ``scan_rate_hz`` is the device's rate (the
    simulator scans once per control cycle instead).
    """

    x_m: float
    y_m: float
    heading_rad: float
    fov_rad: float
    step_rad: float
    max_range_m: float
    noise_sigma_m: float
    resolution_m: float
    scan_rate_hz: float
    model: str = ""

    def __post_init__(self) -> None:
        checks = (
            ("fov", 0.0 < self.fov_rad <= 2.0 * math.pi, "in (0, 360] deg"),
            ("step", 0.0 < self.step_rad <= self.fov_rad, "in (0, fov] deg"),
            ("max_range_m", 0.0 < self.max_range_m < math.inf, "finite and > 0"),
            ("sigma", 0.0 <= self.noise_sigma_m < math.inf, "finite and >= 0"),
            ("resolution", 0.0 <= self.resolution_m < math.inf, "finite and >= 0"),
            ("scan_rate_hz", 0.0 < self.scan_rate_hz < math.inf, "finite and > 0"),
        )
        for name, ok, need in checks:
            if not ok:
                raise ValueError(f"laser {name} must be {need}")
        ratio = self.fov_rad / self.step_rad
        if abs(ratio - round(ratio)) > _BEAM_COUNT_TOL:
            raise ValueError(
                f"laser fov ({math.degrees(self.fov_rad):g} deg) must be a whole number of "
                f"steps ({math.degrees(self.step_rad):g} deg)"
            )

    @property
    def beam_count(self) -> int:
        return round(self.fov_rad / self.step_rad) + 1

    def beam_angles_rad(self) -> tuple[float, ...]:
        """Beam directions in the robot frame, right to left (see the class docstring)."""
        start = self.heading_rad - 0.5 * self.fov_rad
        return tuple(start + k * self.step_rad for k in range(self.beam_count))


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """Geometry and limits of one robot kind.

    ``reference`` is the point the pose refers to: the body centre for the P3-AT, the rear
    axle for the car (bicycle model), and ``body_offset_m`` is how far the body centre lies
    ahead of it. ``laser`` is the robot's laser range finder, None without one.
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
    laser: LaserSpec | None = None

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
        laser=_laser(data["laser"]) if data.get("laser") is not None else None,
    )


def _laser(data: dict[str, object]) -> LaserSpec:
    """The JSON ``"laser"`` object (mm and degrees) as a :class:`LaserSpec` (SI)."""

    def number(key: str, default: float | None = None) -> float:
        value = data.get(key, default)
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise ValueError(f"robot JSON: laser.{key} must be a number, got {value!r}")
        return float(value)

    return LaserSpec(
        x_m=number("x_mm") / 1000.0,
        y_m=number("y_mm") / 1000.0,
        heading_rad=math.radians(number("heading_deg", 0.0)),
        fov_rad=math.radians(number("fov_deg")),
        step_rad=math.radians(number("step_deg")),
        max_range_m=number("max_range_m"),
        noise_sigma_m=number("sigma_mm") / 1000.0,
        resolution_m=number("resolution_mm", 0.0) / 1000.0,
        scan_rate_hz=number("scan_rate_hz"),
        model=str(data.get("model", "")),
    )
