"""The state snapshot the server publishes: plain JSON-able data built from one cycle.

Layout (every key always present; unknown values are ``null``):

- ``seq`` (cycle counter), ``time_s`` (simulated), ``stamp_unix_s`` (wall clock when the
  cycle finished: the websocket latency is measured from it);
- ``run_state`` (idle / running / paused / finished), ``mode``, ``controller``;
- ``pose_true`` / ``pose_est`` / ``pose_odom``: ``{x_m, y_m, heading_rad}`` in the world
  frame (estimate only with ``--localiser on``; no odometry-only track yet: null);
  ``covariance``: the estimate's 2x2 position covariance (m^2), row-major, or null;
- ``attitude_true`` / ``attitude_est``: ``{roll_rad, pitch_rad, yaw_rad}``;
- ``sonar``: ``{ranges_m, origins_xy_m, headings_rad}`` in the world frame;
- ``command``: what was sent, ``{speed_mps, turn_rate_radps, steering_rad}``;
- ``speed_mps``, ``steering_rad``: measured;
- ``explain``: the navigator's :meth:`explain` (forces, arbiter firing, escape);
- ``loop``: ``{step_time_us, cycle_ms, rate_hz}``;
- ``footprint_xy_m``, ``collisions``, ``goal_reached``, ``goal_xy_m``, ``lease``.

Non-finite numbers become ``null`` (JSON has no infinity).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from core.types import Pose2D

__all__ = ["finite_json", "pose_json"]


def finite_json(value: object, digits: int = 5) -> object:
    """A copy of nested data: non-finite floats become ``None``, others are rounded.

    Rounding to ``digits`` decimals (10 um, 10 urad) keeps the wire small and lets
    unchanged values compare equal, so deltas leave them out.
    """
    if isinstance(value, float):
        return round(value, digits) if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): finite_json(v, digits) for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, str | bytes):
        return [finite_json(v, digits) for v in value]
    if hasattr(value, "tolist"):
        return finite_json(value.tolist(), digits)
    return value


def pose_json(pose: Pose2D | None) -> dict[str, float] | None:
    if pose is None:
        return None
    return {"x_m": pose.x_m, "y_m": pose.y_m, "heading_rad": pose.heading_rad}
