"""Geometry for the 3D view: obstacles extruded from the 2D map, attitude quaternions.

Frames: the viser scene is the world frame itself (x east, y north, z up, metres), so a
map point ``(x, y)`` is the scene point ``(x, y, 0)``. Meshes are ``(vertices (V, 3)
float32, faces (F, 3) uint32)``; faces are drawn double-sided, so their winding only
matters for the top's triangulation.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.maps.model import Map, Obstacle

__all__ = ["Mesh", "WallBox", "extrude_polygon", "map_solids", "quat_wxyz", "triangulate"]

Mesh = tuple[npt.NDArray[np.float32], npt.NDArray[np.uint32]]
_CIRCLE_SIDES = 24


@dataclass(frozen=True, slots=True)
class WallBox:
    """A wall segment as a box: centre (m, world), length along ``yaw_rad``, thickness."""

    centre_xy_m: tuple[float, float]
    length_m: float
    thickness_m: float
    yaw_rad: float


def quat_wxyz(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the intrinsic z-y'-x'' (yaw, pitch, roll) rotation."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def _signed_area(pts: list[tuple[float, float]]) -> float:
    return 0.5 * sum(
        pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
        for i in range(len(pts))
    )


def _inside(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float],
            c: tuple[float, float]) -> bool:  # fmt: skip
    def cross(o: tuple[float, float], u: tuple[float, float], v: tuple[float, float]) -> float:
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    return cross(a, b, p) >= 0.0 and cross(b, c, p) >= 0.0 and cross(c, a, p) >= 0.0


def triangulate(pts: list[tuple[float, float]]) -> list[tuple[int, int, int]]:
    """Ear clipping of a simple polygon (either orientation); indices into ``pts``.

    Editors let operators draw concave rooms, so a fan from one vertex is not enough.
    A degenerate polygon that runs out of ears falls back to a fan of what is left.
    """
    n = len(pts)
    if n < 3:
        return []
    order = list(range(n)) if _signed_area(pts) >= 0.0 else list(range(n - 1, -1, -1))
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(order) > 3 and guard < 4 * n * n:
        guard += 1
        m = len(order)
        for k in range(m):
            i0, i1, i2 = order[k - 1], order[k], order[(k + 1) % m]
            a, b, c = pts[i0], pts[i1], pts[i2]
            convex = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 1e-12
            if convex and not any(_inside(pts[j], a, b, c) for j in order if j not in (i0, i1, i2)):
                tris.append((i0, i1, i2))
                order.pop(k)
                break
        else:
            break
    tris.extend((order[0], order[k], order[k + 1]) for k in range(1, len(order) - 1))
    return tris


def extrude_polygon(pts: list[tuple[float, float]], height_m: float) -> Mesh:
    """A prism over the polygon from z = 0 to ``height_m``: top cap and side quads."""
    n = len(pts)
    verts = np.array(
        [(x, y, 0.0) for x, y in pts] + [(x, y, height_m) for x, y in pts], dtype=np.float32
    )
    faces: list[tuple[int, int, int]] = [(a + n, b + n, c + n) for a, b, c in triangulate(pts)]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, j + n), (i, j + n, i + n)]
    return verts, np.array(faces, dtype=np.uint32).reshape(-1, 3)


def _walls_of(points: list[tuple[float, float]], thickness_m: float) -> list[WallBox]:
    out = []
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        length = math.hypot(x1 - x0, y1 - y0)
        if length > 1e-9:
            centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
            out.append(WallBox(centre, length, thickness_m, math.atan2(y1 - y0, x1 - x0)))
    return out


def _solid(o: Obstacle, height_m: float) -> Mesh | list[WallBox]:
    pts = [(float(x), float(y)) for x, y in o.points]
    if o.kind == "circle":
        cx, cy = pts[0]
        ring = [
            (cx + o.radius_m * math.cos(t), cy + o.radius_m * math.sin(t))
            for t in np.linspace(0.0, 2.0 * math.pi, _CIRCLE_SIDES, endpoint=False)
        ]
        return extrude_polygon(ring, height_m)
    if o.kind == "polyline":
        return _walls_of(pts, o.thickness_m)
    return extrude_polygon(pts, height_m)


def map_solids(world_map: Map, height_m: float) -> dict[str, Mesh | list[WallBox]]:
    """Every obstacle's solid by its id, plus ``boundary`` walls when the map has them."""
    out: dict[str, Mesh | list[WallBox]] = {}
    for n, o in enumerate(world_map.obstacles):
        if len(o.points) >= (1 if o.kind == "circle" else 2):
            out[o.id or f"obstacle{n}"] = _solid(o, height_m)
    if world_map.boundary_walls:
        b = world_map.bounds
        ring = [
            (b.xmin_m, b.ymin_m),
            (b.xmax_m, b.ymin_m),
            (b.xmax_m, b.ymax_m),
            (b.xmin_m, b.ymax_m),
            (b.xmin_m, b.ymin_m),
        ]
        out["boundary"] = _walls_of(ring, 0.05)
    return out
