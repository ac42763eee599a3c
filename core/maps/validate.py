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

Self-intersection is :func:`polygon_crossing`, a sweep line in O(n log n): the console
validates every map edit on its event loop, and a pair-by-pair test of a 10 000-vertex
polygon took seconds there.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Iterable, Sequence
from fractions import Fraction

import numpy as np

from core.maps.errors import shown
from core.maps.geometry import (
    first_obstacle_containing,
    obstacle_boxes,
    polygon_area,
    polygon_self_intersection,
)
from core.maps.model import Map, Obstacle, Point
from core.robots import robot_names

__all__ = ["COORDINATE_LIMIT_M", "MIN_CELL_M", "fmt_num", "polygon_crossing", "validate_map"]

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
    crossing = polygon_crossing(pts)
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


# ----------------------------------------------------------------------- self-intersection


def polygon_crossing(
    points: Sequence[Point], *, brute_force_max_vertices: int = 24
) -> tuple[int, int] | None:
    """A pair of edge indices ``(i, j)``, ``i < j``, that cross or touch, else ``None``.

    The rule is that of :func:`core.maps.geometry.polygon_self_intersection` (edge ``i`` runs
    from vertex ``i`` to vertex ``i + 1``, wrapping; edges that share a vertex conflict only
    when they fold back onto each other, all other pairs on any common point), so whether a
    polygon conflicts is the same answer; the pair reported may be another conflicting one.
    Polygons of up to ``brute_force_max_vertices`` vertices go to that function (the same
    pair; it is as fast there); larger ones to a sweep line (Shamos and Hoey's, vertex by
    vertex) in O(n log n), whose orientation tests are exact (a floating-point filter, then
    rational arithmetic when the filter cannot tell). So touching is decided exactly, where
    the pair-by-pair products could misjudge by a rounding a vertex that lies within an ulp
    of an edge. Coordinates must be finite.
    """
    n = len(points)
    if n <= max(3, brute_force_max_vertices):
        return polygon_self_intersection(points)
    pts = [(float(x), float(y)) for x, y in points]
    first_at: dict[Point, int] = {}
    for k, p in enumerate(pts):
        if p in first_at:
            return _repeated_vertex_pair(first_at[p], k, n)
        first_at[p] = k
    return _sweep(pts)


def _repeated_vertex_pair(a: int, b: int, n: int) -> tuple[int, int]:
    """Two conflicting edges when vertices ``a < b`` coincide (``n >= 4``): consecutive ones
    make edge ``e`` a point, which both edges beside it touch; others start two edges at one
    point."""
    if b == a + 1 or (a == 0 and b == n - 1):
        e = a if b == a + 1 else b
        i, j = (e - 1) % n, (e + 1) % n
        return (min(i, j), max(i, j))
    return (a, b)


def _sweep(pts: list[Point]) -> tuple[int, int] | None:
    """The sweep over distinct vertices in (x, y) order. ``status`` holds the edges that
    the sweep line cuts, bottom to top; at each vertex its edges that end there leave it
    and those that start there enter it, and every pair of edges that becomes neighbours in
    it is tested. A vertex lying on an edge other than its own is found when the vertex is
    located in ``status``."""
    n = len(pts)
    order = sorted(range(n), key=pts.__getitem__)
    rank = [0] * n
    for r, k in enumerate(order):
        rank[k] = r
    # Edge e joins vertex e and vertex e + 1; it enters at the earlier one in sweep order.
    enters = [k if rank[k] < rank[(k + 1) % n] else (k + 1) % n for k in range(n)]
    low = [pts[enters[e]] for e in range(n)]
    high = [pts[e if enters[e] != e else (e + 1) % n] for e in range(n)]
    status: list[int] = []
    for k in order:
        v = pts[k]
        incident = ((k - 1) % n, k)
        ending = [e for e in incident if enters[e] != k]
        starting = [e for e in incident if enters[e] == k]
        lo = bisect_left(status, 0, key=lambda e: -_orient(low[e], high[e], v))
        hi = lo
        while hi < len(status) and _orient(low[status[hi]], high[status[hi]], v) == 0:
            hi += 1
        through = status[lo:hi]
        for e in through:
            if e not in ending:  # v lies on an edge that is not one of its own
                other = next(f for f in incident if not _adjacent(e, f, n))
                return (min(e, other), max(e, other))
        if len(through) != len(ending):
            # An edge of v is not where the order says: only a crossing missed before v
            # could do that. Never seen; answer with the pair-by-pair test rather than guess.
            return polygon_self_intersection(pts)
        if len(starting) == 2:
            a, b = starting
            turn = _orient(v, high[a], high[b])
            if turn == 0:  # both leave v in one direction: they overlap
                return (min(a, b), max(a, b))
            starting = [a, b] if turn > 0 else [b, a]
        elif len(ending) == 2 and _orient(v, low[ending[0]], low[ending[1]]) == 0:
            return (min(ending), max(ending))
        status[lo:hi] = starting
        pairs: list[tuple[int, int]] = []
        if starting:
            top = lo + len(starting)
            if lo > 0:
                pairs.append((status[lo - 1], starting[0]))
            if top < len(status):
                pairs.append((starting[-1], status[top]))
        elif 0 < lo < len(status):
            pairs.append((status[lo - 1], status[lo]))
        for e, f in pairs:
            if _edges_conflict(pts, e, f):
                return (min(e, f), max(e, f))
    return None


def _adjacent(e: int, f: int, n: int) -> bool:
    return (e - f) % n in (1, n - 1)


def _edges_conflict(pts: list[Point], e: int, f: int) -> bool:
    """The rule between two edges: neighbours fold back, others share any point."""
    n = len(pts)
    if _adjacent(e, f, n):
        first = e if (f - e) % n == 1 else f
        a, b, c = pts[first], pts[(first + 1) % n], pts[(first + 2) % n]
        return _orient(a, b, c) == 0 and _turns_back(a, b, c)
    return _segments_meet(pts[e], pts[(e + 1) % n], pts[f], pts[(f + 1) % n])


def _turns_back(a: Point, b: Point, c: Point) -> bool:
    """For collinear ``a``, ``b``, ``c`` (``b`` distinct from both): ``c`` lies on ``a``'s side
    of ``b``, so the path a -> b -> c folds back on itself."""
    axis = 0 if a[0] != b[0] else 1
    return (b[axis] - a[axis] > 0) != (c[axis] - b[axis] > 0)


def _segments_meet(p1: Point, p2: Point, q1: Point, q2: Point) -> bool:
    """Whether the closed segments p1-p2 and q1-q2 share a point (exactly)."""
    o1, o2 = _orient(p1, p2, q1), _orient(p1, p2, q2)
    o3, o4 = _orient(q1, q2, p1), _orient(q1, q2, p2)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return (
        (o1 == 0 and _in_box(p1, p2, q1))
        or (o2 == 0 and _in_box(p1, p2, q2))
        or (o3 == 0 and _in_box(q1, q2, p1))
        or (o4 == 0 and _in_box(q1, q2, p2))
    )


def _in_box(p: Point, q: Point, r: Point) -> bool:
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


# Shewchuk's bound on the rounding error of the 2 x 2 determinant below, relative to the
# sum of its products' magnitudes (with eps = 2**-53): beyond it, the sign is right.
_ORIENT_ERROR = (3.0 + 16.0 * 2.0**-53) * 2.0**-53


def _orient(p: Point, q: Point, r: Point) -> int:
    """The exact sign of the turn p -> q -> r: 1 left, -1 right, 0 collinear."""
    if r in (q, p):  # an edge's own endpoint (the filter below cannot tell)
        return 0
    dxq, dyr = q[0] - p[0], r[1] - p[1]
    dyq, dxr = q[1] - p[1], r[0] - p[0]
    left, right = dxq * dyr, dyq * dxr
    det = left - right
    bound = _ORIENT_ERROR * (abs(left) + abs(right))
    if det > bound:
        return 1
    if det < -bound:
        return -1
    # A difference of two floats is zero only when they are equal, so a zero factor makes
    # its product exactly zero; otherwise decide in rational arithmetic.
    if (dxq == 0.0 or dyr == 0.0) and (dyq == 0.0 or dxr == 0.0):
        return 0
    px, py = Fraction(p[0]), Fraction(p[1])
    exact = (Fraction(q[0]) - px) * (Fraction(r[1]) - py) - (Fraction(q[1]) - py) * (
        Fraction(r[0]) - px
    )
    return (exact > 0) - (exact < 0)
