"""Static pymunk geometry from a :class:`~core.maps.Map`.

Every obstacle becomes one or more shapes on the space's static body, in world metres:

- ``polygon`` -> convex ``Poly`` pieces (the polygon itself when convex, which is the fast
  path for the thousands of rectangles of a bitmap import; else pymunk's convex
  decomposition, checked by area, with ear clipping as the fallback);
- ``polyline`` -> one ``Segment`` per leg with radius ``thickness_m / 2`` (capsules, so the
  joints between legs are round and have no gaps);
- ``circle`` -> a ``Circle`` of ``radius_m`` at ``points[0]``;
- axis-aligned rectangles that touch along a full side (the cells of a bitmap import) are
  first merged into larger boxes: the same solid region with a tenth of the shapes, which
  keeps rays and contacts cheap, and no internal seams for the robot to snag on;
- ``boundary_walls`` -> four boxes just outside the bounds. They are thick on purpose
  (``BOUNDARY_THICKNESS_M``) so no speed and timestep can carry the robot through them.

All static shapes share one collision type and one filter category so the robot's contact
counting and the sonar rays can tell them from the robot.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import pymunk
from pymunk.autogeometry import convex_decomposition

from core.maps.model import Map, Obstacle, Point

__all__ = [
    "BOUNDARY_THICKNESS_M",
    "OBSTACLE_CATEGORY",
    "OBSTACLE_COLLISION_TYPE",
    "ROBOT_CATEGORY",
    "ROBOT_COLLISION_TYPE",
    "SurfaceModel",
    "build_static_shapes",
    "convex_pieces",
    "ear_clip",
    "merge_boxes",
    "polygon_area",
]

# Identifiers, not parameters: pymunk needs integer tags to route contacts and queries.
OBSTACLE_COLLISION_TYPE: Final = 1
ROBOT_COLLISION_TYPE: Final = 2
OBSTACLE_CATEGORY: Final = 0b01
ROBOT_CATEGORY: Final = 0b10
BOUNDARY_THICKNESS_M: Final = 1.0

_AREA_REL_TOL = 1e-6
_SNAP_M = 1e-9  # coordinates this close count as the same edge when merging boxes

Box = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax


@dataclass(frozen=True, slots=True)
class SurfaceModel:
    """Contact material of the static world (pymunk multiplies the two bodies' values)."""

    friction: float = 1.0
    elasticity: float = 0.0


def polygon_area(points: Sequence[Point]) -> float:
    """Signed area (shoelace), positive for counter-clockwise vertices."""
    total = 0.0
    n = len(points)
    for i in range(n):
        x0, y0 = points[i]
        x1, y1 = points[(i + 1) % n]
        total += x0 * y1 - x1 * y0
    return 0.5 * total


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _is_convex_ccw(points: Sequence[Point]) -> bool:
    n = len(points)
    return all(_cross(points[i], points[(i + 1) % n], points[(i + 2) % n]) >= 0.0 for i in range(n))


def _dedupe(points: Sequence[Point], closed: bool = True) -> list[Point]:
    """Drop repeated consecutive vertices (and, for a ring, a repeated closing vertex)."""
    out: list[Point] = []
    for p in points:
        if not out or math.dist(out[-1], p) > 1e-12:
            out.append((float(p[0]), float(p[1])))
    if closed and len(out) > 1 and math.dist(out[0], out[-1]) <= 1e-12:
        out.pop()
    return out


def ear_clip(points: Sequence[Point]) -> list[tuple[Point, Point, Point]]:
    """Triangulate a simple counter-clockwise polygon by ear clipping (O(n^3), small n)."""
    remaining = list(points)
    triangles: list[tuple[Point, Point, Point]] = []
    guard = 0
    while len(remaining) > 3 and guard < 4 * len(points) ** 2:
        guard += 1
        n = len(remaining)
        for i in range(n):
            a, b, c = remaining[i - 1], remaining[i], remaining[(i + 1) % n]
            if _cross(a, b, c) <= 0.0:
                continue  # reflex or flat corner: not an ear
            inside = any(
                _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0
                for p in remaining
                if p not in (a, b, c)
            )
            if not inside:
                triangles.append((a, b, c))
                del remaining[i]
                break
        else:
            break  # degenerate input (self-touching): keep what we have
    if len(remaining) == 3 and polygon_area(remaining) > 0.0:
        triangles.append((remaining[0], remaining[1], remaining[2]))
    return triangles


def convex_pieces(points: Sequence[Point]) -> list[list[Point]]:
    """Split a simple polygon (either winding) into counter-clockwise convex pieces."""
    ring = _dedupe(points)
    if len(ring) < 3:
        return []
    area = polygon_area(ring)
    if area < 0.0:
        ring.reverse()
        area = -area
    if area == 0.0:
        return []
    if _is_convex_ccw(ring):
        return [ring]
    try:
        hulls = convex_decomposition([*ring, ring[0]], 0.0)
        pieces = [_dedupe([(v.x, v.y) for v in hull]) for hull in hulls]
        covered = sum(abs(polygon_area(p)) for p in pieces)
        if abs(covered - area) <= _AREA_REL_TOL * area:
            return pieces
    except AssertionError:
        pass  # pymunk refused the ring (e.g. self-touching): triangulate instead
    return [list(t) for t in ear_clip(ring)]


def _as_box(obstacle: Obstacle) -> Box | None:
    """The box of an axis-aligned rectangle polygon, else None."""
    if obstacle.kind != "polygon" or len(obstacle.points) != 4:
        return None
    pts = obstacle.points
    for i in range(4):
        (ax, ay), (bx, by) = pts[i], pts[(i + 1) % 4]
        if ax != bx and ay != by:
            return None
    xs = sorted({p[0] for p in pts})
    ys = sorted({p[1] for p in pts})
    if len(xs) != 2 or len(ys) != 2:
        return None
    return (xs[0], ys[0], xs[1], ys[1])


def _merge_runs(boxes: list[Box], axis: int) -> list[Box]:
    """Merge boxes sharing their extent across ``axis`` and touching along ``axis``."""
    lo, hi = axis, axis + 2
    across_lo, across_hi = 1 - axis, 3 - axis
    ordered = sorted(boxes, key=lambda b: (b[across_lo], b[across_hi], b[lo]))
    merged: list[Box] = []
    for box in ordered:
        if merged:
            last = merged[-1]
            same_band = (
                abs(last[across_lo] - box[across_lo]) <= _SNAP_M
                and abs(last[across_hi] - box[across_hi]) <= _SNAP_M
            )
            if same_band and box[lo] <= last[hi] + _SNAP_M:
                grown = list(last)
                grown[hi] = max(last[hi], box[hi])
                merged[-1] = (grown[0], grown[1], grown[2], grown[3])
                continue
        merged.append(box)
    return merged


def merge_boxes(boxes: list[Box]) -> list[Box]:
    """Fewer boxes covering the same region: rows into strips, then strips into blocks."""
    return _merge_runs(_merge_runs(boxes, axis=0), axis=1)


def _box_shape(body: pymunk.Body, box: Box) -> pymunk.Shape:
    x0, y0, x1, y1 = box
    return pymunk.Poly(body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _obstacle_shapes(body: pymunk.Body, obstacle: Obstacle) -> list[pymunk.Shape]:
    if obstacle.kind == "polygon":
        return [pymunk.Poly(body, piece) for piece in convex_pieces(obstacle.points)]
    if obstacle.kind == "polyline":
        radius_m = 0.5 * obstacle.thickness_m
        pts = _dedupe(obstacle.points, closed=False)
        if len(pts) == 1:
            return [pymunk.Circle(body, max(radius_m, 1e-3), pts[0])]
        return [pymunk.Segment(body, a, b, radius_m) for a, b in itertools.pairwise(pts)]
    if obstacle.kind == "circle":
        if not obstacle.points or obstacle.radius_m <= 0.0:
            return []
        return [pymunk.Circle(body, obstacle.radius_m, obstacle.points[0])]
    raise ValueError(f"unknown obstacle kind {obstacle.kind!r}")


def _boundary_shapes(body: pymunk.Body, world_map: Map) -> list[pymunk.Shape]:
    b = world_map.bounds
    t = BOUNDARY_THICKNESS_M
    boxes = (
        (b.xmin_m - t, b.ymin_m - t, b.xmax_m + t, b.ymin_m),  # south
        (b.xmin_m - t, b.ymax_m, b.xmax_m + t, b.ymax_m + t),  # north
        (b.xmin_m - t, b.ymin_m, b.xmin_m, b.ymax_m),  # west
        (b.xmax_m, b.ymin_m, b.xmax_m + t, b.ymax_m),  # east
    )
    return [_box_shape(body, box) for box in boxes]


def build_static_shapes(
    body: pymunk.Body,
    world_map: Map,
    surface: SurfaceModel = SurfaceModel(),
    merge: bool = True,
) -> list[pymunk.Shape]:
    """All static shapes of ``world_map`` attached to ``body`` (not yet added to a space).

    ``merge=False`` keeps one shape per rectangle (for comparisons).
    """
    shapes: list[pymunk.Shape] = []
    boxes: list[Box] = []
    for obstacle in world_map.obstacles:
        box = _as_box(obstacle) if merge else None
        if box is not None:
            boxes.append(box)
        else:
            shapes.extend(_obstacle_shapes(body, obstacle))
    shapes.extend(_box_shape(body, box) for box in merge_boxes(boxes))
    if world_map.boundary_walls:
        shapes.extend(_boundary_shapes(body, world_map))
    obstacle_filter = pymunk.ShapeFilter(categories=OBSTACLE_CATEGORY)
    for shape in shapes:
        shape.collision_type = OBSTACLE_COLLISION_TYPE
        shape.filter = obstacle_filter
        shape.friction = surface.friction
        shape.elasticity = surface.elasticity
    return shapes
