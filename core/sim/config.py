"""Value types of the simulator: run settings, physics tuning, scans and snapshots (SI)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from core.sim.noise import SonarNoise
from core.sim.world import SurfaceModel
from core.types import BoolArray, FloatArray, Pose2D

__all__ = [
    "SENSOR_SETS",
    "LaserScan",
    "LaserSnapshot",
    "PhysicsTuning",
    "SensorSet",
    "SimConfig",
    "SimSnapshot",
    "SonarScan",
]

#: Which range sensors the simulator runs (see :class:`SimConfig`).
SensorSet = Literal["sonar", "laser", "sonar+laser"]
SENSOR_SETS: tuple[str, ...] = get_args(SensorSet)


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Run settings: physics substep (s), rays per sonar beam, noise, firing order, seed,
    and the range sensors.

    ``sensors`` is ``"sonar"`` (the default), ``"laser"`` or ``"sonar+laser"``; a laser needs
    a robot with a :class:`~core.robots.LaserSpec`. With ``"laser"`` alone the sonar scan
    keeps its shape (one range per disc, as the navigators expect) but every reading is at
    the sonar's maximum range and never fresh, so nothing is learned from it.
    """

    physics_dt_s: float = 0.02
    rays_per_beam: int = 3
    noise: SonarNoise = field(default_factory=SonarNoise)
    firing_order: bool = False
    firing_period_s: float = 0.04
    seed: int = 0
    sensors: SensorSet = "sonar"

    def __post_init__(self) -> None:
        if self.sensors not in SENSOR_SETS:
            allowed = ", ".join(repr(s) for s in SENSOR_SETS)
            raise ValueError(f"sensors must be one of {allowed}; got {self.sensors!r}")
        if not self.physics_dt_s > 0.0:
            raise ValueError(f"physics_dt_s must be > 0, got {self.physics_dt_s}")
        if self.rays_per_beam < 1:
            raise ValueError(f"rays_per_beam must be >= 1, got {self.rays_per_beam}")
        if not self.firing_period_s > 0.0:
            raise ValueError(f"firing_period_s must be > 0, got {self.firing_period_s}")

    @property
    def has_sonar(self) -> bool:
        return self.sensors in ("sonar", "sonar+laser")

    @property
    def has_laser(self) -> bool:
        return self.sensors in ("laser", "sonar+laser")


@dataclass(frozen=True, slots=True)
class PhysicsTuning:
    """Contact and drive-coupling constants (SI). The defaults suit robots of 5-50 kg.

    ``drive_accel_mps2`` and ``drive_yaw_accel_radps2`` bound the force and torque the drive
    may apply (as accelerations of the robot's own mass and inertia): well above what the
    drive model asks in free space, small beside the contact's resistance.
    """

    robot_friction: float = 0.3
    surface: SurfaceModel = field(default_factory=SurfaceModel)
    collision_slop_m: float = 0.002
    solver_iterations: int = 20
    drive_accel_mps2: float = 30.0
    drive_yaw_accel_radps2: float = 300.0
    contact_release_s: float = 0.1


@dataclass(frozen=True, slots=True)
class SonarScan:
    """Sonar readings at ``time_s``: ``ranges_m[i]`` of sonar ``i``, ``fresh[i]`` if new."""

    time_s: float
    ranges_m: FloatArray
    fresh: BoolArray


@dataclass(frozen=True, slots=True)
class LaserScan:
    """One laser scan at ``time_s`` (robot frame, SI).

    ``ranges_m[k]`` is beam ``k``'s range from the mount along ``angles_rad[k]`` (robot
    frame: 0 = forward, counter-clockwise positive, the mount's heading included), right to
    left. A range of ``max_range_m`` means "no echo". The mount sits at
    ``(mount_x_m, mount_y_m)`` about the pose's reference point.
    """

    time_s: float
    ranges_m: FloatArray
    angles_rad: FloatArray
    mount_x_m: float
    mount_y_m: float
    max_range_m: float


@dataclass(frozen=True, slots=True)
class LaserSnapshot:
    """The latest laser scan in world coordinates (m, rad), for renderers.

    Beam ``k`` starts at ``origin_xy_m`` and runs ``ranges_m[k]`` along the world angle
    ``angles_rad[k]``; ``heading_rad`` is the laser's axis. Placed with the pose the scan
    was taken at, so the echoes land where they were seen.
    """

    time_s: float
    ranges_m: tuple[float, ...]
    angles_rad: tuple[float, ...]
    origin_xy_m: tuple[float, float]
    heading_rad: float
    max_range_m: float


@dataclass(frozen=True, slots=True)
class SimSnapshot:
    """Everything a renderer needs, in world coordinates (m, rad)."""

    time_s: float
    pose: Pose2D
    speed_mps: float
    turn_rate_radps: float
    steering_rad: float
    footprint: tuple[tuple[float, float], ...]
    sonar_origins: tuple[tuple[float, float], ...]
    sonar_ranges_m: tuple[float, ...]
    sonar_headings_rad: tuple[float, ...]
    collisions: int
    in_contact: bool
    laser: LaserSnapshot | None = None
