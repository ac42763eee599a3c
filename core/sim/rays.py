"""Ray batches in the world: the one transform the sonar and the laser rigs share.

A rig keeps its rays in the robot frame as rows ``(x0, y0, x1, y1)`` (start and end, m);
:func:`place_rays` turns them into the world frame at a pose, in place, with one matrix
product: ``points = local · R + shift``, where ``R`` rotates both points of a row by the
heading and ``shift`` adds the pose's position to both.
"""

from __future__ import annotations

import math

import numpy as np

from core.types import FloatArray

__all__ = ["place_rays"]


def place_rays(
    local: FloatArray,
    rotation: FloatArray,
    shift: FloatArray,
    out: FloatArray,
    x_m: float,
    y_m: float,
    heading_rad: float,
) -> None:
    """``out`` (n x 4) = the rays ``local`` placed at the pose; ``rotation`` (4 x 4) and
    ``shift`` (4) are the caller's scratch arrays, reused from call to call."""
    c = math.cos(heading_rad)
    s = math.sin(heading_rad)
    rotation[0, 0] = rotation[2, 2] = c
    rotation[0, 1] = rotation[2, 3] = s
    rotation[1, 0] = rotation[3, 2] = -s
    rotation[1, 1] = rotation[3, 3] = c
    shift[0] = shift[2] = x_m
    shift[1] = shift[3] = y_m
    np.matmul(local, rotation, out=out)
    out += shift
