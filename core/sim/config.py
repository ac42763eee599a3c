"""Value types of the simulator: run settings, physics tuning, scans and snapshots (SI)."""

from __future__ import annotations

from dataclasses import dataclass, field

from core.sim.noise import SonarNoise
from core.sim.world import SurfaceModel
from core.types import BoolArray, FloatArray, Pose2D

__all__ = ["PhysicsTuning", "SimConfig", "SimSnapshot", "SonarScan"]


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Run settings: physics substep (s), rays per sonar beam, noise, firing order, seed."""

    physics_dt_s: float = 0.02
    rays_per_beam: int = 3
    noise: SonarNoise = field(default_factory=SonarNoise)
    firing_order: bool = False
    firing_period_s: float = 0.04
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.physics_dt_s > 0.0:
            raise ValueError(f"physics_dt_s must be > 0, got {self.physics_dt_s}")
        if self.rays_per_beam < 1:
            raise ValueError(f"rays_per_beam must be >= 1, got {self.rays_per_beam}")
        if not self.firing_period_s > 0.0:
            raise ValueError(f"firing_period_s must be > 0, got {self.firing_period_s}")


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
