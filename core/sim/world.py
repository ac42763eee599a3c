"""Static pymunk geometry from a :class:`~core.maps.Map`.

Every obstacle becomes one or more shapes on the space's static body, in world metres:

- ``polygon`` -> convex ``Poly`` pieces (the polygon itself when convex, which is the fast
  path for the thousands of rectangles of a bitmap import; else an earcut triangulation
  whose triangles are merged across their shared edges while the union stays convex:
  Hertel and Mehlhorn's method, at most four times the fewest convex pieces). pymunk's own
  ``convex_decomposition`` is not used: it is marked beta and crashed the process (a
  segfault, which no ``try`` catches) on a drawn star-shaped polygon;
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

import mapbox_earcut
import numpy as np
import pymunk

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
    "merge_boxes",
    "polygon_area",
    "triangulate",
]

# Identifiers, not parameters: pymunk needs integer tags to route contacts and queries.
OBSTACLE_COLLISION_TYPE: Final = 1
ROBOT_COLLISION_TYPE: Final = 2
OBSTACLE_CATEGORY: Final = 0b01
ROBOT_CATEGORY: Final = 0b10
BOUNDARY_THICKNESS_M: Final = 1.0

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


def triangulate(points: Sequence[Point]) -> list[tuple[Point, Point, Point]]:
    """Triangles (counter-clockwise) covering a simple polygon (either winding), by earcut.

    Zero-area triangles (collinear vertices) are left out: they add no solid.
    """
    ring = _dedupe(points)
    return [(ring[a], ring[b], ring[c]) for a, b, c in _triangle_indices(ring)]


def _triangle_indices(ring: Sequence[Point]) -> list[tuple[int, int, int]]:
    if len(ring) < 3:
        return []
    flat = mapbox_earcut.triangulate_float64(
        np.asarray(ring, dtype=np.float64), np.array([len(ring)], dtype=np.uint32)
    )
    out: list[tuple[int, int, int]] = []
    for k in range(0, len(flat), 3):
        a, b, c = (int(i) for i in flat[k : k + 3])
        turn = _cross(ring[a], ring[b], ring[c])
        if turn > 0.0:
            out.append((a, b, c))
        elif turn < 0.0:
            out.append((a, c, b))
    return out


def _merge_convex(ring: Sequence[Point], triangles: list[tuple[int, int, int]]) -> list[list[int]]:
    """Hertel-Mehlhorn: drop each shared edge whose two pieces' union stays convex."""
    pieces: dict[int, list[int]] = {k: list(t) for k, t in enumerate(triangles)}
    owner: dict[tuple[int, int], int] = {}
    for k, piece in pieces.items():
        for i, u in enumerate(piece):
            owner[(u, piece[(i + 1) % len(piece)])] = k
    shared = [(u, v) for (u, v) in owner if u < v and (v, u) in owner]
    for u, v in shared:
        p_id, q_id = owner.get((u, v)), owner.get((v, u))
        if p_id is None or q_id is None or p_id == q_id:
            continue
        p, q = pieces[p_id], pieces[q_id]
        iu = p.index(u)
        p_rot = p[iu + 1 :] + p[: iu + 1]  # v ... u (p runs u -> v)
        iv = q.index(v)
        q_rot = q[iv + 1 :] + q[: iv + 1]  # u ... v (q runs v -> u)
        merged = p_rot + q_rot[1:-1]
        n = len(merged)
        corners = (merged.index(u), merged.index(v))
        if any(
            _cross(ring[merged[c - 1]], ring[merged[c]], ring[merged[(c + 1) % n]]) < 0.0
            for c in corners
        ):
            continue
        pieces[p_id] = merged
        del pieces[q_id]
        del owner[(u, v)], owner[(v, u)]
        for i, a in enumerate(merged):
            owner[(a, merged[(i + 1) % n])] = p_id
    return list(pieces.values())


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
    return [[ring[i] for i in piece] for piece in _merge_convex(ring, _triangle_indices(ring))]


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
