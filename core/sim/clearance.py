"""How close the robot's footprint comes to the obstacles (metres), for metrics.

The footprint is the ``length_m x width_m`` box centred ``body_offset_m`` ahead of the pose
reference point. Obstacles are the simulator's static shapes (:mod:`core.sim.world`), seen
here as capsules: a segment with a radius (polygon edges have radius 0, walls of a polyline
half their thickness, a circle is a segment of zero length). The clearance is 0 when the
footprint overlaps a shape (Chipmunk's shape query decides), else the smallest distance
between the box's edges and a capsule's core segment, less the capsule's radius.

Only capsules near the footprint are examined. Chipmunk's nearest-point query from the box
centre bounds the answer, which sets the search margin around the box in one go (when
nothing is within ``_FIRST_WINDOW_M`` of the centre, the margin starts there and grows);
the answer stays exact and large maps stay cheap.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from core.maps.model import Map
from core.robots import RobotSpec
from core.sim.world import OBSTACLE_CATEGORY, build_static_shapes
from core.types import FloatArray, Pose2D

__all__ = ["ClearanceProbe", "capsules_of", "footprint_clearance"]

_FIRST_WINDOW_M = 1.0
_CACHE_SIZE = 4


def capsules_of(shapes: list[pymunk.Shape]) -> FloatArray:
    """Rows ``ax, ay, bx, by, radius`` for every static shape (world frame): a polygon's
    edges, a segment, a circle as a zero-length capsule. Shape (N, 5)."""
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


class ClearanceProbe:
    """Answers clearance queries for one map and one robot (build once, query often)."""

    def __init__(self, world_map: Map, robot: RobotSpec) -> None:
        self._robot = robot
        self._half_length_m = 0.5 * robot.length_m
        self._half_width_m = 0.5 * robot.width_m
        self._space = pymunk.Space()
        shapes = build_static_shapes(self._space.static_body, world_map)
        if shapes:
            self._space.add(*shapes)
        self._caps = capsules_of(shapes)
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
        self._filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY)
        self._box.filter = self._filter

    def _centre(self, pose: Pose2D) -> tuple[float, float, float, float]:
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        offset = self._robot.body_offset_m
        return pose.x_m + offset * c, pose.y_m + offset * s, c, s

    def corners(self, pose: Pose2D) -> FloatArray:
        """Footprint corners in the world frame, counter-clockwise, shape (4, 2)."""
        cx, cy, c, s = self._centre(pose)
        hl, hw = self._half_length_m, self._half_width_m
        local = np.array([(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)])
        return np.column_stack(
            (cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1])
        )

    def overlaps(self, pose: Pose2D) -> bool:
        cx, cy, _, _ = self._centre(pose)
        self._body.position = (cx, cy)
        self._body.angle = pose.heading_rad
        return bool(self._space.shape_query(self._box))

    def clearance(self, pose: Pose2D) -> float:
        """Smallest footprint-to-obstacle distance (m); 0 on overlap, inf with no obstacles."""
        if self._caps.shape[0] == 0:
            return math.inf
        if self.overlaps(pose):
            return 0.0
        cx, cy, c, s = self._centre(pose)
        # The box holds the disc of its half-width, so the obstacle nearest the centre bounds
        # the answer: D <= d_centre - inscribed radius. Every capsule closer than that lies
        # within the same margin of the box's bounding box: one pass, no window growth.
        inscribed_m = min(self._half_length_m, self._half_width_m)
        nearest = self._space.point_query_nearest((cx, cy), _FIRST_WINDOW_M, self._filter)
        window = (
            max(0.0, nearest.distance - inscribed_m) + 1e-9
            if nearest is not None
            else _FIRST_WINDOW_M
        )
        ex = abs(c) * self._half_length_m + abs(s) * self._half_width_m
        ey = abs(s) * self._half_length_m + abs(c) * self._half_width_m
        while True:
            near = np.nonzero(
                (self._hi_x >= cx - ex - window)
                & (self._lo_x <= cx + ex + window)
                & (self._hi_y >= cy - ey - window)
                & (self._lo_y <= cy + ey + window)
            )[0]
            if near.size:
                best = self._distance(self._caps[near], cx, cy, c, s)
                if best <= window or window >= self._max_window_m:
                    return best
            elif window >= self._max_window_m:
                return math.inf
            window *= 4.0

    def _distance(self, caps: FloatArray, cx: float, cy: float, c: float, s: float) -> float:
        """Box-to-capsule distance, minimised, with the box not touching any capsule.

        Works in the box frame (box = [-hl, hl] x [-hw, hw]). A segment and a box apart from
        each other are closest at a segment end or at a box corner, so both are checked.
        """
        hl, hw = self._half_length_m, self._half_width_m
        # Segment ends in the box frame: rotate by -heading about the centre.
        dx = caps[:, [0, 2]] - cx
        dy = caps[:, [1, 3]] - cy
        px = c * dx + s * dy
        py = c * dy - s * dx
        # Ends to the box: (S, 2).
        end_d = np.hypot(np.maximum(np.abs(px) - hl, 0.0), np.maximum(np.abs(py) - hw, 0.0))
        # Box corners to the segments: (4, S).
        ax, ay = px[:, 0], py[:, 0]
        ux, uy = px[:, 1] - ax, py[:, 1] - ay
        length_sq = np.maximum(ux * ux + uy * uy, 1e-300)
        qx = _CORNER_SIGNS[:, 0:1] * hl - ax
        qy = _CORNER_SIGNS[:, 1:2] * hw - ay
        t = np.clip((qx * ux + qy * uy) / length_sq, 0.0, 1.0)
        corner_d = np.hypot(qx - t * ux, qy - t * uy)
        per_cap = np.minimum(end_d.min(axis=1), corner_d.min(axis=0)) - caps[:, 4]
        return max(0.0, float(per_cap.min()))


_CORNER_SIGNS = np.array([(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)])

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
