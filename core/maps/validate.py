"""Cross-field rules of a map, checked on the in-memory :class:`~core.maps.model.Map`.

Problems are reported with the JSON field paths of ``docs/map-format.md`` (``starts[0].x``,
``obstacles[3].points``), because that is where a user fixes them; list indices are the
positions in the map's tuples, which the JSON reader and writer preserve.

Rules: bounds non-empty; the robot is a known one; polygons have >= 3 distinct vertices, a
non-zero area and no self-intersection; polylines have >= 2 points and no zero-length
segment; sizes are positive; obstacle ids, start names, goal names and access point names are
unique; starts and goals lie inside the bounds and outside every obstacle; scenarios name
existing starts and goals. Obstacles and access points may extend beyond the bounds. Every
coordinate and size lies within :data:`COORDINATE_LIMIT_M` of the origin (an obstacle
beyond it is reported and not checked further: its geometry would overflow).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from core.maps.errors import shown
from core.maps.geometry import (
    first_obstacle_containing,
    obstacle_boxes,
    polygon_area,
    polygon_self_intersection,
)
from core.maps.model import Map, Obstacle
from core.robots import robot_names

__all__ = ["COORDINATE_LIMIT_M", "MIN_CELL_M", "fmt_num", "validate_map"]

COORDINATE_LIMIT_M = 1e7
"""Coordinates and sizes of a map lie within +-this many metres (10 000 km: UTM eastings and
northings fit). Beyond it the products in the geometry tests overflow, and a pixel or
lattice cell of :data:`MIN_CELL_M` would no longer be distinguishable from its neighbour."""

MIN_CELL_M = 1e-6
"""The smallest pixel or lattice cell an importer accepts (a micrometre): smaller cells
round away at map coordinates and give zero-size obstacles."""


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
    for name, value in (
        ("xmin", b.xmin_m),
        ("ymin", b.ymin_m),
        ("xmax", b.xmax_m),
        ("ymax", b.ymax_m),
    ):
        if not abs(value) <= COORDINATE_LIMIT_M:
            problems.append(f"bounds.{name}: {_beyond(value)}")
    robots = robot_names()
    if m.robot not in robots:
        problems.append(f"robot: unknown robot {shown(m.robot)} (robots: {', '.join(robots)})")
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
            known = _listing(start_names)
            problems.append(
                f"scenarios[{i}].start: unknown start {shown(sc.start)} (starts: {known})"
            )
        if sc.goal not in goal_names:
            known = _listing(goal_names)
            problems.append(f"scenarios[{i}].goal: unknown goal {shown(sc.goal)} (goals: {known})")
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
        label = f" (id {shown(m.obstacles[k].id)})" if m.obstacles[k].id else ""
        out.append(
            f"{where}: ({fmt_num(x)}, {fmt_num(y)}) lies inside obstacles[{k}]{label}; "
            "move it into free space"
        )
    return out


def _outside_bounds(m: Map, where: str, x: float, y: float) -> list[str]:
    b = m.bounds
    out = []
    for axis, value in (("x", x), ("y", y)):
        if not abs(value) <= COORDINATE_LIMIT_M:
            out.append(f"{where}.{axis}: {_beyond(value)}")
    if out:
        return out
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


def _beyond(value: float) -> str:
    return (
        f"{float(value)!r} is beyond +-{COORDINATE_LIMIT_M:g} m; maps are in metres around "
        "their origin, so move the map (or convert its units)"
    )


def _obstacle_problems(where: str, o: Obstacle) -> list[str]:
    pts = o.points
    for i, p in enumerate(pts):
        for axis, value in zip("xy", p, strict=True):
            if not abs(value) <= COORDINATE_LIMIT_M:
                at = f"{where}.center" if o.kind == "circle" else f"{where}.points[{i}]"
                return [f"{at}.{axis}: {_beyond(value)}"]
    for size_name, size in (("radius_m", o.radius_m), ("thickness_m", o.thickness_m)):
        if not abs(size) <= COORDINATE_LIMIT_M:
            return [f"{where}.{size_name}: {_beyond(size)}"]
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
    # About the first vertex: the shoelace's products of absolute coordinates cancel (to
    # exactly 0) for small cells far from the origin, e.g. 5 cm cells at UTM coordinates.
    x0, y0 = pts[0]
    if polygon_area([(x - x0, y - y0) for x, y in pts]) == 0.0:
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
                f"{field}[{i}].{key}: duplicate {key} {shown(v)} (also {field}[{first[v]}]); "
                f"{key}s must be unique"
            )
        else:
            first[v] = i
    return out


def _pt(p: tuple[float, float]) -> str:
    return f"[{fmt_num(p[0])}, {fmt_num(p[1])}]"


def _listing(names: list[str], most: int = 10) -> str:
    """Names for a message: at most ``most`` of them, each cut short."""
    if not names:
        return "none defined"
    shown_names = [n if len(n) <= 40 else n[:37] + "..." for n in names[:most]]
    more = f" and {len(names) - most} more" if len(names) > most else ""
    return ", ".join(shown_names) + more
