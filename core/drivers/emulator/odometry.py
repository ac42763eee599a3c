"""The emulated firmware's odometry: the simulated body's motion, plus optional noise.

State: x_m, y_m and an unwrapped heading_rad in the odometry frame (origin and +x where
the robot stood at OPEN or SETO), metres and radians. Each control tick carries the body's
displacement, taken in its own frame (forward, lateral, turn), into the odometry frame.
With noise, every tick adds independent Gaussian errors whose variance grows with the
distance moved, so the error after a path of length L has a standard deviation of
``noise_per_m * sqrt(L)`` in each axis (and ``heading_noise_rad_per_m * sqrt(L)``).
"""

from __future__ import annotations

import math

import numpy as np

from ...types import Pose2D, wrap_angle

__all__ = ["EmulatedOdometry"]


class EmulatedOdometry:
    def __init__(
        self, noise_per_m: float, heading_noise_rad_per_m: float, rng: np.random.Generator
    ) -> None:
        self._noise_per_m = noise_per_m
        self._heading_noise_rad_per_m = heading_noise_rad_per_m
        self._rng = rng
        self.x_m = 0.0
        self.y_m = 0.0
        self.heading_rad = 0.0  # unwrapped

    def reset(self) -> None:
        self.x_m = self.y_m = self.heading_rad = 0.0

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x_m, self.y_m, wrap_angle(self.heading_rad))

    def integrate(self, before: Pose2D, after: Pose2D) -> None:
        """Add the body's move from ``before`` to ``after`` (world poses)."""
        dx, dy = after.x_m - before.x_m, after.y_m - before.y_m
        c, s = math.cos(before.heading_rad), math.sin(before.heading_rad)
        forward, lateral = c * dx + s * dy, -s * dx + c * dy
        turn = wrap_angle(after.heading_rad - before.heading_rad)
        distance = math.hypot(forward, lateral)
        if distance > 0.0 and (self._noise_per_m or self._heading_noise_rad_per_m):
            sigma = math.sqrt(distance)
            forward += self._rng.normal(0.0, self._noise_per_m * sigma)
            lateral += self._rng.normal(0.0, self._noise_per_m * sigma)
            turn += self._rng.normal(0.0, self._heading_noise_rad_per_m * sigma)
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        self.x_m += c * forward - s * lateral
        self.y_m += s * forward + c * lateral
        self.heading_rad += turn
