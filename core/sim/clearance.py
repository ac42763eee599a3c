"""How close the robot's footprint comes to the obstacles (metres), for metrics.

The footprint is the ``length_m x width_m`` box centred ``body_offset_m`` ahead of the pose
reference point. Obstacles are the simulator's static shapes (:mod:`core.sim.world`), seen
here as capsules: a segment with a radius (polygon edges have radius 0, walls of a polyline
half their thickness, a circle is a segment of zero length). The clearance is 0 when the
footprint overlaps a shape (Chipmunk's shape query decides), else the smallest distance
between the box's edges and a capsule's core segment, less the capsule's radius.

Only capsules near the footprint are examined: the search window starts at
``_FIRST_WINDOW_M`` around the box and grows until it holds a capsule closer than the
window's margin, so the answer is exact and large maps stay cheap.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from core.maps.model import Map
from core.robots import RobotSpec
from core.sim.world import OBSTACLE_CATEGORY, build_static_shapes
from core.types import FloatArray, Pose2D

__all__ = ["ClearanceProbe", "footprint_clearance"]

_FIRST_WINDOW_M = 1.0
_CACHE_SIZE = 4


def _capsules(shapes: list[pymunk.Shape]) -> FloatArray:
    """Rows ``ax, ay, bx, by, radius`` for every static shape (world frame)."""
    rows: list[tuple[float, float, float, float, float]] = []
    for shape in shapes:
        if isinstance(shape, pymunk.Poly):
            verts = shape.get_vertices()
            for i, a in enumerate(verts):
                b = verts[(i + 1) % len(verts)]
                rows.append((a.x, a.y, b.x, b.y, shape.radius))
        elif isinstance(shape, pymunk.Segment):
            rows.append((shape.a.x, shape.a.y, shape.b.x, shape.b.y, shape.radius))
        elif isinstance(shape, pymunk.Circle):
            c = shape.offset
            rows.append((c.x, c.y, c.x, c.y, shape.radius))
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def _point_segment_distance(
    px: FloatArray, py: FloatArray, ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray
) -> FloatArray:
    """Distance from points to segments, elementwise with broadcasting."""
    ex, ey = bx - ax, by - ay
    length_sq = ex * ex + ey * ey
    safe = np.where(length_sq > 0.0, length_sq, 1.0)
    t = np.clip(((px - ax) * ex + (py - ay) * ey) / safe, 0.0, 1.0)
    t = np.where(length_sq > 0.0, t, 0.0)
    return np.asarray(np.hypot(px - (ax + t * ex), py - (ay + t * ey)), dtype=np.float64)


class ClearanceProbe:
    """Answers clearance queries for one map and one robot (build once, query often)."""

    def __init__(self, world_map: Map, robot: RobotSpec) -> None:
        self._robot = robot
        self._space = pymunk.Space()
        shapes = build_static_shapes(self._space.static_body, world_map)
        if shapes:
            self._space.add(*shapes)
        self._caps = _capsules(shapes)
        caps = self._caps
        r = caps[:, 4]
        self._lo_x = np.minimum(caps[:, 0], caps[:, 2]) - r
        self._hi_x = np.maximum(caps[:, 0], caps[:, 2]) + r
        self._lo_y = np.minimum(caps[:, 1], caps[:, 3]) - r
        self._hi_y = np.maximum(caps[:, 1], caps[:, 3]) + r
        b = world_map.bounds
        self._max_window_m = 2.0 * math.hypot(b.width_m, b.height_m) + 10.0
        self._body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._box = pymunk.Poly.create_box(self._body, (robot.length_m, robot.width_m))
        self._box.filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY)

    def corners(self, pose: Pose2D) -> FloatArray:
        """Footprint corners in the world frame, counter-clockwise, shape (4, 2)."""
        spec = self._robot
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        cx = pose.x_m + spec.body_offset_m * c
        cy = pose.y_m + spec.body_offset_m * s
        hl, hw = 0.5 * spec.length_m, 0.5 * spec.width_m
        local = np.array([(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)])
        return np.column_stack(
            (cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1])
        )

    def overlaps(self, pose: Pose2D) -> bool:
        spec = self._robot
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        self._body.position = (pose.x_m + spec.body_offset_m * c, pose.y_m + spec.body_offset_m * s)
        self._body.angle = pose.heading_rad
        return bool(self._space.shape_query(self._box))

    def clearance(self, pose: Pose2D) -> float:
        """Smallest footprint-to-obstacle distance (m); 0 on overlap, inf with no obstacles."""
        if self._caps.shape[0] == 0:
            return math.inf
        if self.overlaps(pose):
            return 0.0
        box = self.corners(pose)
        x_lo, y_lo = box.min(axis=0)
        x_hi, y_hi = box.max(axis=0)
        window = _FIRST_WINDOW_M
        while True:
            near = np.nonzero(
                (self._hi_x >= x_lo - window)
                & (self._lo_x <= x_hi + window)
                & (self._hi_y >= y_lo - window)
                & (self._lo_y <= y_hi + window)
            )[0]
            if near.size:
                best = self._distance(box, self._caps[near])
                if best <= window or window >= self._max_window_m:
                    return best
            elif window >= self._max_window_m:
                return math.inf
            window *= 4.0

    @staticmethod
    def _distance(box: FloatArray, caps: FloatArray) -> float:
        ax, ay, bx, by, radius = (caps[:, k] for k in range(5))
        # Box corners against the capsules' core segments: (4, S).
        d_corner = _point_segment_distance(
            box[:, 0:1], box[:, 1:2], ax[None], ay[None], bx[None], by[None]
        )
        # Segment end points against the box edges: (S, 4) for each end.
        ex0, ey0 = box[:, 0][None], box[:, 1][None]
        nxt = np.roll(box, -1, axis=0)
        ex1, ey1 = nxt[:, 0][None], nxt[:, 1][None]
        d_a = _point_segment_distance(ax[:, None], ay[:, None], ex0, ey0, ex1, ey1)
        d_b = _point_segment_distance(bx[:, None], by[:, None], ex0, ey0, ex1, ey1)
        per_cap = np.minimum(d_corner.min(axis=0), np.minimum(d_a.min(axis=1), d_b.min(axis=1)))
        return float(max(0.0, float((per_cap - radius).min())))


_probes: dict[tuple[int, str], tuple[Map, RobotSpec, ClearanceProbe]] = {}


def footprint_clearance(world_map: Map, robot: RobotSpec, pose: Pose2D) -> float:
    """Smallest distance (m) from the footprint at ``pose`` to any obstacle; 0 if overlapping.

    Probes for the last few (map, robot) pairs are kept, keyed by the map object's identity
    (maps are immutable), so calling this every control cycle costs a query, not a rebuild.
    """
    key = (id(world_map), robot.name)
    entry = _probes.get(key)
    if entry is None or entry[0] is not world_map or (entry[1] is not robot and entry[1] != robot):
        if len(_probes) >= _CACHE_SIZE:
            _probes.pop(next(iter(_probes)))
        entry = (world_map, robot, ClearanceProbe(world_map, robot))
        _probes[key] = entry
    return entry[2].clearance(pose)
