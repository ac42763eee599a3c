"""Cross-field rules of a map, checked on the in-memory :class:`~core.maps.model.Map`.

Problems are reported with the JSON field paths of ``docs/map-format.md`` (``starts[0].x``,
``obstacles[3].points``), because that is where a user fixes them; list indices are the
positions in the map's tuples, which the JSON reader and writer preserve.

Rules: bounds non-empty; the robot is a known one; polygons have >= 3 distinct vertices, a
non-zero area and no self-intersection; polylines have >= 2 points and no zero-length
segment; sizes are positive; obstacle ids, start names, goal names and access point names are
unique; starts and goals lie inside the bounds and outside every obstacle; scenarios name
existing starts and goals. Obstacles and access points may extend beyond the bounds.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from core.maps.geometry import (
    first_obstacle_containing,
    obstacle_boxes,
    polygon_area,
    polygon_self_intersection,
)
from core.maps.model import Map, Obstacle
from core.robots import robot_names

__all__ = ["fmt_num", "validate_map"]


def fmt_num(value: float) -> str:
    """A number as a user wrote it: ``8`` rather than ``8.0``, else the shortest repr."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def validate_map(m: Map) -> list[str]:
    """Every rule the map breaks, one sentence each; empty when the map is valid."""
    problems: list[str] = []
    b = m.bounds
    if not m.name.strip():
        problems.append("name: must not be empty; give the map a name")
    if not b.xmin_m < b.xmax_m:
        problems.append(
            f"bounds: xmax ({fmt_num(b.xmax_m)}) must be greater than xmin ({fmt_num(b.xmin_m)})"
        )
    if not b.ymin_m < b.ymax_m:
        problems.append(
            f"bounds: ymax ({fmt_num(b.ymax_m)}) must be greater than ymin ({fmt_num(b.ymin_m)})"
        )
    robots = robot_names()
    if m.robot not in robots:
        problems.append(f"robot: unknown robot {m.robot!r} (robots: {', '.join(robots)})")
    for i, obstacle in enumerate(m.obstacles):
        problems.extend(_obstacle_problems(f"obstacles[{i}]", obstacle))
    problems.extend(_duplicates("obstacles", "id", (o.id for o in m.obstacles), skip_empty=True))
    problems.extend(_duplicates("starts", "name", (s.name for s in m.starts)))
    problems.extend(_duplicates("goals", "name", (g.name for g in m.goals)))
    problems.extend(_duplicates("access_points", "name", (a.name for a in m.access_points)))
    boxes = obstacle_boxes(m.obstacles)
    for i, s in enumerate(m.starts):
        problems.extend(_place_problems(m, boxes, f"starts[{i}]", s.name, s.x_m, s.y_m))
    for i, g in enumerate(m.goals):
        problems.extend(_place_problems(m, boxes, f"goals[{i}]", g.name, g.x_m, g.y_m))
    for i, ap in enumerate(m.access_points):
        where = f"access_points[{i}]"
        if not ap.name.strip():
            problems.append(f"{where}.name: must not be empty")
        if not ap.gamma > 0:
            problems.append(f"{where}.gamma: must be > 0, got {ap.gamma!r}")
        if not ap.sigma_db >= 0:
            problems.append(f"{where}.sigma_db: must be >= 0, got {ap.sigma_db!r}")
    start_names = [s.name for s in m.starts]
    goal_names = [g.name for g in m.goals]
    for i, sc in enumerate(m.scenarios):
        if sc.start not in start_names:
            known = ", ".join(start_names) or "none defined"
            problems.append(f"scenarios[{i}].start: unknown start {sc.start!r} (starts: {known})")
        if sc.goal not in goal_names:
            known = ", ".join(goal_names) or "none defined"
            problems.append(f"scenarios[{i}].goal: unknown goal {sc.goal!r} (goals: {known})")
    return problems


def _place_problems(
    m: Map, boxes: np.ndarray, where: str, name: str, x: float, y: float
) -> list[str]:
    """A start or goal: named, inside the bounds, not inside an obstacle."""
    out = []
    if not name.strip():
        out.append(f"{where}.name: must not be empty; name it so scenarios can refer to it")
    out.extend(_outside_bounds(m, where, x, y))
    k = first_obstacle_containing(x, y, m.obstacles, boxes)
    if k is not None:
        label = f" (id {m.obstacles[k].id!r})" if m.obstacles[k].id else ""
        out.append(
            f"{where}: ({fmt_num(x)}, {fmt_num(y)}) lies inside obstacles[{k}]{label}; "
            "move it into free space"
        )
    return out


def _outside_bounds(m: Map, where: str, x: float, y: float) -> list[str]:
    b = m.bounds
    out = []
    if not b.xmin_m <= x <= b.xmax_m:
        out.append(
            f"{where}.x: {float(x)!r} is outside bounds [{fmt_num(b.xmin_m)}, {fmt_num(b.xmax_m)}]"
            "; move it inside or widen the bounds"
        )
    if not b.ymin_m <= y <= b.ymax_m:
        out.append(
            f"{where}.y: {float(y)!r} is outside bounds [{fmt_num(b.ymin_m)}, {fmt_num(b.ymax_m)}]"
            "; move it inside or widen the bounds"
        )
    return out


def _obstacle_problems(where: str, o: Obstacle) -> list[str]:
    pts = o.points
    if o.kind == "circle":
        if len(pts) != 1:
            return [f"{where}: a circle has exactly one centre point, got {len(pts)}"]
        if not o.radius_m > 0:
            return [f"{where}.radius_m: must be > 0, got {o.radius_m!r}"]
        return []
    if o.kind == "polyline":
        out = []
        if len(pts) < 2:
            out.append(f"{where}.points: a polyline needs at least 2 points, got {len(pts)}")
        if not o.thickness_m > 0:
            out.append(f"{where}.thickness_m: must be > 0, got {o.thickness_m!r}")
        for i in range(len(pts) - 1):
            if pts[i] == pts[i + 1]:
                out.append(
                    f"{where}.points[{i + 1}]: repeats the previous point {_pt(pts[i])}; "
                    "drop it (zero-length segment)"
                )
        return out
    if len(pts) < 3:
        return [f"{where}.points: a polygon needs at least 3 points, got {len(pts)}"]
    seen: dict[tuple[float, float], int] = {}
    for i, p in enumerate(pts):
        if p in seen:
            hint = (
                "polygons close themselves; drop the last point"
                if i == len(pts) - 1 and seen[p] == 0
                else "list each vertex once"
            )
            return [f"{where}.points[{i}]: repeats points[{seen[p]}] {_pt(p)}; {hint}"]
        seen[p] = i
    crossing = polygon_self_intersection(pts)
    if crossing is not None:
        i, j = crossing
        return [
            f"{where}.points: polygon is self-intersecting (edge {i} meets edge {j}); "
            "order the vertices around the outline, or split it into simple polygons"
        ]
    if polygon_area(pts) == 0.0:
        return [f"{where}.points: polygon has zero area (its points are collinear)"]
    return []


def _duplicates(
    field: str, key: str, values: Iterable[str], *, skip_empty: bool = False
) -> list[str]:
    first: dict[str, int] = {}
    out = []
    for i, v in enumerate(values):
        if skip_empty and not v:
            continue
        if v in first:
            out.append(
                f"{field}[{i}].{key}: duplicate {key} {v!r} (also {field}[{first[v]}]); "
                f"{key}s must be unique"
            )
        else:
            first[v] = i
    return out


def _pt(p: tuple[float, float]) -> str:
    return f"[{fmt_num(p[0])}, {fmt_num(p[1])}]"
