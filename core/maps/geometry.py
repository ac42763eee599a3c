"""Small planar geometry used to validate maps and to test points against obstacles.

Points are ``(x_m, y_m)`` tuples in the world frame. Tests are exact in floating point
(no tolerance) except where stated: validation must not reject a map for rounding noise,
so "touching" means sharing a point exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from core.maps.model import Obstacle, Point

__all__ = [
    "first_obstacle_containing",
    "obstacle_boxes",
    "point_in_obstacle",
    "point_in_polygon",
    "polygon_area",
    "polygon_self_intersection",
    "segment_distance",
]


def polygon_area(points: Sequence[Point]) -> float:
    """Signed area (shoelace): positive when the vertices run counter-clockwise."""
    total = 0.0
    n = len(points)
    for i in range(n):
        x0, y0 = points[i]
        x1, y1 = points[(i + 1) % n]
        total += x0 * y1 - x1 * y0
    return 0.5 * total


def point_in_polygon(x_m: float, y_m: float, points: Sequence[Point]) -> bool:
    """Even-odd ray test; points exactly on an edge may fall either way."""
    inside = False
    n = len(points)
    for i in range(n):
        xa, ya = points[i]
        xb, yb = points[(i - 1) % n]
        if (ya > y_m) != (yb > y_m):
            x_cross = xa + (y_m - ya) * (xb - xa) / (yb - ya)
            if x_m < x_cross:
                inside = not inside
    return inside


def segment_distance(x_m: float, y_m: float, a: Point, b: Point) -> float:
    """Euclidean distance from a point to the segment ``a``-``b``."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length_sq = dx * dx + dy * dy
    t = 0.0 if length_sq == 0.0 else ((x_m - ax) * dx + (y_m - ay) * dy) / length_sq
    t = min(1.0, max(0.0, t))
    return math.hypot(x_m - (ax + t * dx), y_m - (ay + t * dy))


def point_in_obstacle(x_m: float, y_m: float, obstacle: Obstacle) -> bool:
    """Whether a point lies inside the obstacle's solid body."""
    pts = obstacle.points
    if obstacle.kind == "circle":
        return math.hypot(x_m - pts[0][0], y_m - pts[0][1]) < obstacle.radius_m
    if obstacle.kind == "polyline":
        half = 0.5 * obstacle.thickness_m
        return any(
            segment_distance(x_m, y_m, pts[i], pts[i + 1]) < half for i in range(len(pts) - 1)
        )
    return point_in_polygon(x_m, y_m, pts)


def obstacle_boxes(obstacles: Sequence[Obstacle]) -> np.ndarray:
    """Axis-aligned boxes ``float64[n, 4]`` = ``(xmin, ymin, xmax, ymax)`` around each body.

    An obstacle without points (malformed; validation reports it) gets an empty box,
    ``(inf, inf, -inf, -inf)``, which holds no point.
    """
    boxes = np.empty((len(obstacles), 4), dtype=np.float64)
    for k, o in enumerate(obstacles):
        if not o.points:
            boxes[k] = (math.inf, math.inf, -math.inf, -math.inf)
            continue
        xs = [p[0] for p in o.points]
        ys = [p[1] for p in o.points]
        pad = (
            o.radius_m
            if o.kind == "circle"
            else (0.5 * o.thickness_m if o.kind == "polyline" else 0.0)
        )
        boxes[k] = (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)
    return boxes


def first_obstacle_containing(
    x_m: float, y_m: float, obstacles: Sequence[Obstacle], boxes: np.ndarray | None = None
) -> int | None:
    """Index of the first obstacle whose body holds the point, else ``None``.

    ``boxes`` (from :func:`obstacle_boxes`) lets many queries share one precomputation; the
    box test discards almost every obstacle before the exact one runs.
    """
    if not obstacles:
        return None
    if boxes is None:
        boxes = obstacle_boxes(obstacles)
    near = (boxes[:, 0] <= x_m) & (x_m <= boxes[:, 2]) & (boxes[:, 1] <= y_m) & (y_m <= boxes[:, 3])
    for k in np.flatnonzero(near).tolist():
        if point_in_obstacle(x_m, y_m, obstacles[k]):
            return int(k)
    return None


def polygon_self_intersection(points: Sequence[Point]) -> tuple[int, int] | None:
    """The first pair of edge indices ``(i, j)`` that cross or touch, else ``None``.

    Edge ``i`` runs from vertex ``i`` to vertex ``i + 1`` (wrapping). Edges that share a vertex
    only conflict when they fold back onto each other (collinear and overlapping); all other
    pairs conflict on any common point. Vectorised over ``j`` so large polygons stay fast.
    """
    n = len(points)
    if n < 3:
        return None
    if n <= _SCALAR_MAX_VERTICES:
        return _self_intersection_scalar(points)
    p = np.asarray(points, dtype=np.float64)
    a = p
    b = np.roll(p, -1, axis=0)
    d = b - a
    for i in range(n):
        # Adjacent edge i+1 shares vertex i+1: a fold-back is collinear with opposite direction.
        k = (i + 1) % n
        cross_adj = d[i, 0] * d[k, 1] - d[i, 1] * d[k, 0]
        if cross_adj == 0.0 and d[i, 0] * d[k, 0] + d[i, 1] * d[k, 1] < 0.0:
            return (i, k)
        # Edge n-1 is adjacent to edge 0 through vertex 0, so edge 0 stops one short.
        j = np.arange(i + 2, n if i > 0 else n - 1)
        if j.size == 0:
            continue
        hits = _segments_touch(a[i], b[i], a[j], b[j])
        if hits.any():
            return (i, int(j[np.argmax(hits)]))
    return None


_SCALAR_MAX_VERTICES = 24
"""Below this many vertices plain Python beats numpy's per-call overhead (most obstacles)."""


def _self_intersection_scalar(pts: Sequence[Point]) -> tuple[int, int] | None:
    """Same contract as :func:`polygon_self_intersection`, one pair at a time."""
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        k = (i + 1) % n
        c = pts[(k + 1) % n]
        dx0, dy0 = b[0] - a[0], b[1] - a[1]
        dx1, dy1 = c[0] - b[0], c[1] - b[1]
        if dx0 * dy1 - dy0 * dx1 == 0.0 and dx0 * dx1 + dy0 * dy1 < 0.0:
            return (i, k)
        for j in range(i + 2, n if i > 0 else n - 1):
            if _touch(a, b, pts[j], pts[(j + 1) % n]):
                return (i, j)
    return None


def _turn(p: Point, q: Point, r: Point) -> float:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _within(p: Point, q: Point, r: Point) -> bool:
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def _touch(p1: Point, p2: Point, q1: Point, q2: Point) -> bool:
    o1, o2 = _turn(p1, p2, q1), _turn(p1, p2, q2)
    o3, o4 = _turn(q1, q2, p1), _turn(q1, q2, p2)
    if ((o1 > 0 > o2) or (o1 < 0 < o2)) and ((o3 > 0 > o4) or (o3 < 0 < o4)):
        return True
    return (
        (o1 == 0 and _within(p1, p2, q1))
        or (o2 == 0 and _within(p1, p2, q2))
        or (o3 == 0 and _within(q1, q2, p1))
        or (o4 == 0 and _within(q1, q2, p2))
    )


def _orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Sign of the turn p -> q -> r: +1 left, -1 right, 0 collinear."""
    turn = (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
        r[..., 0] - p[..., 0]
    )
    result: np.ndarray = np.sign(turn)
    return result


def _on_segment(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """For collinear p, q, r: whether r lies within the box of segment p-q."""
    lo = np.minimum(p, q)
    hi = np.maximum(p, q)
    result: np.ndarray = np.all((r >= lo) & (r <= hi), axis=-1)
    return result


def _segments_touch(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Whether segment p1-p2 shares any point with each segment q1[k]-q2[k].

    Two segments meet iff they cross strictly, or an endpoint of one lies on the other.
    """
    o1 = _orient(p1, p2, q1)
    o2 = _orient(p1, p2, q2)
    o3 = _orient(q1, q2, p1)
    o4 = _orient(q1, q2, p2)
    p1b = np.broadcast_to(p1, q1.shape)
    p2b = np.broadcast_to(p2, q1.shape)
    result: np.ndarray = (
        ((o1 * o2 < 0) & (o3 * o4 < 0))
        | ((o1 == 0) & _on_segment(p1b, p2b, q1))
        | ((o2 == 0) & _on_segment(p1b, p2b, q2))
        | ((o3 == 0) & _on_segment(q1, q2, p1b))
        | ((o4 == 0) & _on_segment(q1, q2, p2b))
    )
    return result
