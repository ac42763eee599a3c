"""The built-in worlds in ``maps/*.json``: well formed, and fit for the robots they are for.

Each file is read as plain JSON and checked against the nfnav-map version 1 layout, then
against design rules that make a world worth running for a reactive, sonar-based robot of
the P3-AT's size (circumscribed radius 0.40 m):

- every start and goal lies inside the bounds and at least 0.6 m from every obstacle (and
  from the boundary walls);
- every scenario's goal is reachable from its start on a 0.05 m grid whose obstacles are
  inflated by 0.40 m, and through passages no narrower than the map's stated minimum;
- maps meant to be narrow (doors, gaps) cannot be crossed through anything wider;
- each world has the feature it recreates (a trap that the direct line runs into, a slalom
  that passes obstacles on both sides, a maze, access points for RSSI localisation, ...).

Geometry here is independent of ``core.maps`` on purpose: the files are checked against the
format itself; when the loader ``core.maps.load_map_json`` exists, it must agree.
Coordinates are world metres (x east, y north); headings in the files are degrees.

These rules are for the original worlds (``BUILTIN``) only. ``maps/<name>_doors.json`` are
the same worlds with real-building doors (0.9-1.0 m), which break the 2 m rule on purpose;
tests/test_door_worlds.py checks them. Every ``maps/*.json`` must be one or the other.
"""

from __future__ import annotations

import importlib
import itertools
import json
import math
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from core.robots import robot_names

Doc = dict[str, Any]
Array = npt.NDArray[np.float64]

MAPS_DIR = Path(__file__).resolve().parents[1] / "maps"
CELL_M = 0.05
ROBOT_RADIUS_M = 0.40  # P3-AT circumscribed radius; the car (0.35 m) is smaller
CLEARANCE_M = 0.6

# Per map: the narrowest passage its runs need (m), and for maps that are meant to be tight,
# the width no route may offer (m). Doors and gaps are about 2 m: the widest opening the
# reactive navigator needs to pass a door it meets at an angle (README, "Limits").
# Both are checked by inflating obstacles by half the width.
PASSAGES_M: dict[str, tuple[float, float | None]] = {
    "parallel_walls": (2.0, None),
    "cluttered": (1.0, None),
    "rooms": (1.8, 2.1),
    "u_trap": (1.6, None),
    "double_walls": (1.6, None),
    "narrow_passages": (2.0, 2.3),
    "maze_middle": (1.8, None),
    "maze_corner": (1.8, None),
    "autolab16": (1.8, 2.1),
}
BUILTIN = sorted(PASSAGES_M)
DOOR_SUFFIX = "_doors"  # maps/<builtin>_doors.json: tests/test_door_worlds.py

TOP_KEYS = {
    "format", "version", "name", "description", "source", "robot", "bounds",
    "boundary_walls", "obstacles", "starts", "goals", "scenarios", "access_points",
}  # fmt: skip
OBSTACLE_KEYS = {
    "polygon": ({"type", "points"}, {"id"}),
    "rectangle": ({"type", "min", "max"}, {"id"}),
    "polyline": ({"type", "points"}, {"id", "thickness_m"}),
    "circle": ({"type", "center", "radius_m"}, {"id"}),
}


@cache
def load_doc(name: str) -> Doc:
    doc: Doc = json.loads((MAPS_DIR / f"{name}.json").read_text())
    return doc


def all_map_names() -> list[str]:
    return sorted(p.stem for p in MAPS_DIR.glob("*.json"))


# --- structure -------------------------------------------------------------------------


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _is_xy(v: object) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_num(c) for c in v)


def _polygon_is_simple(points: list[list[float]]) -> bool:
    """No two non-adjacent edges meet (vertex-sharing neighbours excepted), non-zero area."""
    n = len(points)
    p = np.asarray(points, dtype=float)
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    if area == 0.0:
        return False

    def orient(a: Array, b: Array, c: Array) -> float:
        return float(np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])))

    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue
            a, b, c, d = p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]
            if orient(a, b, c) * orient(a, b, d) <= 0 and orient(c, d, a) * orient(c, d, b) <= 0:
                return False
    return True


def structure_problems(doc: Doc) -> list[str]:
    """Every way the document departs from the nfnav-map v1 layout, one line each."""
    out: list[str] = []
    if set(doc) - TOP_KEYS:
        out.append(f"unknown top-level keys {sorted(set(doc) - TOP_KEYS)}")
    if doc.get("format") != "nfnav-map" or doc.get("version") != 1:
        out.append("format/version must be 'nfnav-map'/1")
    for key in ("name", "description", "source", "robot"):
        if not isinstance(doc.get(key), str) or not doc[key].strip():
            out.append(f"{key}: must be a non-empty string")
    if doc.get("robot") not in robot_names():
        out.append(f"robot {doc.get('robot')!r} is not one of {robot_names()}")
    if not isinstance(doc.get("boundary_walls"), bool):
        out.append("boundary_walls: must be true or false")
    b = doc.get("bounds", {})
    if set(b) != {"xmin", "ymin", "xmax", "ymax"} or not all(_is_num(v) for v in b.values()):
        out.append("bounds: needs numeric xmin, ymin, xmax, ymax")
    elif not (b["xmin"] < b["xmax"] and b["ymin"] < b["ymax"]):
        out.append("bounds: empty")
    for i, ob in enumerate(doc.get("obstacles", [])):
        kind = ob.get("type")
        if kind not in OBSTACLE_KEYS:
            out.append(f"obstacles[{i}]: unknown type {kind!r}")
            continue
        required, optional = OBSTACLE_KEYS[kind]
        if not required <= set(ob) <= required | optional:
            out.append(f"obstacles[{i}]: keys {sorted(ob)}, want {sorted(required)} + optional")
            continue
        if kind == "circle" and not (_is_xy(ob["center"]) and _is_num(ob["radius_m"])):
            out.append(f"obstacles[{i}]: circle needs center [x, y] and radius_m")
        elif kind == "circle" and ob["radius_m"] <= 0:
            out.append(f"obstacles[{i}]: radius_m must be > 0")
        if kind == "rectangle" and not (
            _is_xy(ob["min"]) and _is_xy(ob["max"])
            and ob["min"][0] < ob["max"][0] and ob["min"][1] < ob["max"][1]
        ):  # fmt: skip
            out.append(f"obstacles[{i}]: rectangle needs numeric min < max")
        if kind in ("polygon", "polyline"):
            pts = ob["points"]
            need = 3 if kind == "polygon" else 2
            if not (isinstance(pts, list) and len(pts) >= need and all(map(_is_xy, pts))):
                out.append(f"obstacles[{i}]: {kind} needs >= {need} points [x, y]")
            elif kind == "polygon" and not _polygon_is_simple(pts):
                out.append(f"obstacles[{i}]: polygon is not simple")
            elif kind == "polyline" and any(a == b for a, b in itertools.pairwise(pts)):
                out.append(f"obstacles[{i}]: polyline repeats a point")
        if kind == "polyline" and not (_is_num(t := ob.get("thickness_m", 0.1)) and t > 0):
            out.append(f"obstacles[{i}]: thickness_m must be > 0")
    places = {"starts": {"name", "x", "y", "heading_deg"}, "goals": {"name", "x", "y"}}
    places["access_points"] = {"name", "x", "y", "p0_dbm", "gamma", "sigma_db"}
    for key, keys in places.items():
        items = doc.get(key, [])
        for i, item in enumerate(items):
            if set(item) != keys or not isinstance(item["name"], str) or not item["name"]:
                out.append(f"{key}[{i}]: keys {sorted(item)}, want {sorted(keys)}")
            elif not all(_is_num(item[k]) for k in keys - {"name"}):
                out.append(f"{key}[{i}]: non-numeric field")
        names = [item.get("name") for item in items]
        if len(set(names)) != len(names):
            out.append(f"{key}: duplicate names {names}")
    ids = [ob.get("id", "") for ob in doc.get("obstacles", [])]
    if "" in ids or len(set(ids)) != len(ids):
        out.append(f"obstacles: every obstacle needs a unique id, got {ids}")
    start_names = {s["name"] for s in doc.get("starts", [])}
    goal_names = {g["name"] for g in doc.get("goals", [])}
    pairs = [(sc.get("start"), sc.get("goal")) for sc in doc.get("scenarios", [])]
    if not pairs:
        out.append("scenarios: list the start/goal pairs to run")
    for i, (s, g) in enumerate(pairs):
        if s not in start_names or g not in goal_names:
            out.append(f"scenarios[{i}]: {s!r} -> {g!r} does not name a start and a goal")
    if len(set(pairs)) != len(pairs):
        out.append("scenarios: duplicate pairs")
    return out


# --- geometry --------------------------------------------------------------------------


def _segment_distance(x: Array, y: Array, a: list[float], b: list[float]) -> Array:
    dx, dy = b[0] - a[0], b[1] - a[1]
    t = np.clip(((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.asarray(np.hypot(x - (a[0] + t * dx), y - (a[1] + t * dy)))


def _outline(ob: Doc) -> list[list[float]]:
    if ob["type"] == "rectangle":
        (x0, y0), (x1, y1) = ob["min"], ob["max"]
        return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    return list(ob["points"])


def obstacle_distance(ob: Doc, x: Array, y: Array) -> Array:
    """Distance (m) from each point to the obstacle's solid body; 0 inside it.

    Polylines are the points within thickness/2 of their segments (round ends).
    """
    if ob["type"] == "circle":
        cx, cy = ob["center"]
        return np.asarray(np.maximum(np.hypot(x - cx, y - cy) - ob["radius_m"], 0.0))
    pts = _outline(ob)
    if ob["type"] == "polyline":
        segs = itertools.pairwise(pts)
        d = np.min([_segment_distance(x, y, a, b) for a, b in segs], axis=0)
        return np.asarray(np.maximum(d - 0.5 * ob.get("thickness_m", 0.1), 0.0))
    edges = zip(pts, pts[1:] + pts[:1], strict=True)
    d = np.min([_segment_distance(x, y, a, b) for a, b in edges], axis=0)
    inside = np.zeros(np.shape(x), dtype=bool)
    for (xa, ya), (xb, yb) in zip(pts, pts[-1:] + pts[:-1], strict=True):
        crosses = (ya > y) != (yb > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = xa + (y - ya) * (xb - xa) / (yb - ya)
        inside ^= crosses & (x < x_cross)
    return np.asarray(np.where(inside, 0.0, d))


def clearance(doc: Doc, x: Array, y: Array) -> Array:
    """Distance (m) to the nearest obstacle or, when the map has them, boundary wall."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    d = np.full(np.shape(x), np.inf)
    for ob in doc["obstacles"]:
        d = np.minimum(d, obstacle_distance(ob, x, y))
    if doc["boundary_walls"]:
        b = doc["bounds"]
        walls = np.min([x - b["xmin"], b["xmax"] - x, y - b["ymin"], b["ymax"] - y], axis=0)
        d = np.minimum(d, np.maximum(walls, 0.0))
    return d


@cache
def clearance_grid(name: str) -> tuple[Array, Array, Array]:
    """Cell-centre x, y (m) and clearance (m) on a CELL_M grid over the bounds, [row=y, col=x]."""
    doc = load_doc(name)
    b = doc["bounds"]
    xs = np.arange(b["xmin"] + CELL_M / 2, b["xmax"], CELL_M)
    ys = np.arange(b["ymin"] + CELL_M / 2, b["ymax"], CELL_M)
    gx, gy = np.meshgrid(xs, ys)
    return xs, ys, clearance(doc, gx, gy)


def _cell(name: str, x: float, y: float) -> tuple[int, int]:
    xs, ys, _ = clearance_grid(name)
    return int(np.argmin(np.abs(ys - y))), int(np.argmin(np.abs(xs - x)))


def connected(
    name: str, radius_m: float, a: tuple[float, float], b: tuple[float, float], *, diagonal: bool
) -> bool:
    """Whether a disc of ``radius_m`` can move from a to b on the grid.

    Call with ``diagonal=False`` (4-connected) to claim reachability and ``diagonal=True``
    (8-connected) to claim unreachability, so that squeezing diagonally between two cells
    never decides a result in the map's favour.
    """
    free = clearance_grid(name)[2] > radius_m
    structure = ndimage.generate_binary_structure(2, 2 if diagonal else 1)
    labels, _ = ndimage.label(free, structure=structure)
    la, lb = labels[_cell(name, *a)], labels[_cell(name, *b)]
    return bool(la != 0 and la == lb)


@cache
def shortest_paths(name: str, start: tuple[float, float]) -> tuple[Array, npt.NDArray[np.int32]]:
    """Dijkstra from ``start`` over free cells (robot-radius inflation), 8-connected without
    cutting corners: path length (m) to every cell, and predecessors."""
    free = clearance_grid(name)[2] > ROBOT_RADIUS_M
    h, w = free.shape
    ids = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = slice(0, h - dy), slice(dy, h)
        c0, c1 = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(1, w), slice(0, w - 1))
        ok = free[r0, c0] & free[r1, c1]
        if dx and dy:
            ok &= free[r1, c0] & free[r0, c1]
        rows.append(ids[r0, c0][ok])
        cols.append(ids[r1, c1][ok])
        costs.append(np.full(int(ok.sum()), CELL_M * math.hypot(dx, dy)))
    graph = csr_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), (h * w, h * w)
    )
    r, c = _cell(name, *start)
    dist, pred = dijkstra(graph, directed=False, indices=r * w + c, return_predecessors=True)
    return dist.reshape(h, w), pred


def path_points(name: str, start: tuple[float, float], goal: tuple[float, float]) -> Array:
    """The shortest path's cell centres from goal back to start, shape (n, 2)."""
    xs, ys, _ = clearance_grid(name)
    _, pred = shortest_paths(name, start)
    r, c = _cell(name, *goal)
    node, out = r * len(xs) + c, []
    while node >= 0:
        out.append((xs[node % len(xs)], ys[node // len(xs)]))
        node = pred[node]
    return np.asarray(out)


def first_hit(doc: Doc, a: tuple[float, float], b: tuple[float, float]) -> float | None:
    """Distance (m) along the straight line a->b to the first obstacle body, else None."""
    length = math.dist(a, b)
    s = np.arange(0.0, length, 0.01)
    x, y = a[0] + (b[0] - a[0]) * s / length, a[1] + (b[1] - a[1]) * s / length
    hits = np.flatnonzero(clearance(doc, x, y) <= 0.0)
    return float(s[hits[0]]) if hits.size else None


def ray_clear_m(doc: Doc, p: tuple[float, float], heading_rad: float, max_m: float) -> float:
    s = np.arange(0.0, max_m, 0.01)
    d = clearance(doc, p[0] + s * math.cos(heading_rad), p[1] + s * math.sin(heading_rad))
    hits = np.flatnonzero(d <= 0.0)
    return float(s[hits[0]]) if hits.size else math.inf


def scenarios(doc: Doc) -> list[tuple[Doc, Doc]]:
    starts = {s["name"]: s for s in doc["starts"]}
    goals = {g["name"]: g for g in doc["goals"]}
    return [(starts[sc["start"]], goals[sc["goal"]]) for sc in doc["scenarios"]]


def xy(p: Doc) -> tuple[float, float]:
    return float(p["x"]), float(p["y"])


def _samples(ob: Doc) -> tuple[Array, float]:
    """Points along the obstacle's core (outline, centre line or centre) and the core's radius."""
    if ob["type"] == "circle":
        return np.asarray([ob["center"]], dtype=float), float(ob["radius_m"])
    pts = _outline(ob)
    closed = ob["type"] != "polyline"
    segs = zip(pts, pts[1:] + pts[:1] if closed else pts[1:], strict=False)
    out = [np.linspace(a, b, max(2, int(math.dist(a, b) / 0.01))) for a, b in segs]
    radius = 0.5 * ob.get("thickness_m", 0.1) if ob["type"] == "polyline" else 0.0
    return np.concatenate(out), radius


def gap_m(a: Doc, b: Doc) -> float:
    """Free distance (m) between two obstacles (0 when they touch or overlap)."""
    best = math.inf
    for one, other in ((a, b), (b, a)):
        pts, radius = _samples(one)
        best = min(best, float(np.min(obstacle_distance(other, pts[:, 0], pts[:, 1]))) - radius)
    return max(best, 0.0)


def _wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


# --- every map -------------------------------------------------------------------------


def test_the_builtin_worlds_are_all_there() -> None:
    missing = set(BUILTIN) - set(all_map_names())
    assert not missing, f"maps/ lacks {sorted(missing)}"


def test_every_map_file_is_a_builtin_world_or_its_door_version() -> None:
    # Nothing in maps/ goes unchecked: the originals here, the door versions in
    # tests/test_door_worlds.py.
    doors = {f"{name}{DOOR_SUFFIX}" for name in BUILTIN}
    unknown = set(all_map_names()) - set(BUILTIN) - doors
    assert not unknown, f"maps/ holds {sorted(unknown)}: neither a built-in world nor *_doors"


@pytest.mark.parametrize("name", BUILTIN)
def test_map_follows_the_format(name: str) -> None:
    doc = load_doc(name)
    assert structure_problems(doc) == []
    assert doc["name"] == name, "a map's name is its file name"
    if name in PASSAGES_M:
        assert "fig" in doc["source"], "built-in worlds cite the thesis figure they recreate"


@pytest.mark.parametrize("name", BUILTIN)
def test_starts_and_goals_are_inside_and_clear(name: str) -> None:
    doc = load_doc(name)
    b = doc["bounds"]
    for p in doc["starts"] + doc["goals"]:
        assert b["xmin"] <= p["x"] <= b["xmax"] and b["ymin"] <= p["y"] <= b["ymax"], p
        room = float(clearance(doc, np.asarray(p["x"]), np.asarray(p["y"])))
        assert room >= CLEARANCE_M, f"{p['name']} is only {room:.2f} m from an obstacle"


@pytest.mark.parametrize("name", BUILTIN)
def test_every_scenario_is_reachable_by_the_robot(name: str) -> None:
    doc = load_doc(name)
    min_passage_m = PASSAGES_M.get(name, (2 * ROBOT_RADIUS_M + 0.1, None))[0]
    for start, goal in scenarios(doc):
        a, b = xy(start), xy(goal)
        assert connected(name, ROBOT_RADIUS_M, a, b, diagonal=False), (start, goal)
        assert connected(name, 0.5 * min_passage_m - 0.05, a, b, diagonal=False), (
            f"{start['name']} -> {goal['name']} needs a passage narrower than {min_passage_m} m"
        )
        dist, _ = shortest_paths(name, a)
        path_m = float(dist[_cell(name, *b)])
        assert math.dist(a, b) - 0.1 <= path_m < math.inf


@pytest.mark.parametrize("name", [n for n, (_, wide) in PASSAGES_M.items() if wide is not None])
def test_tight_worlds_offer_no_wide_route(name: str) -> None:
    wide_m = PASSAGES_M[name][1]
    assert wide_m is not None
    for start, goal in scenarios(load_doc(name)):
        assert not connected(name, 0.5 * wide_m, xy(start), xy(goal), diagonal=True), (
            f"{start['name']} -> {goal['name']} has a route wider than {wide_m} m"
        )


@pytest.mark.parametrize("name", BUILTIN)
def test_starts_face_roughly_toward_their_goals(name: str) -> None:
    for start, goal in scenarios(load_doc(name)):
        bearing_deg = math.degrees(math.atan2(goal["y"] - start["y"], goal["x"] - start["x"]))
        assert abs(_wrap_deg(start["heading_deg"] - bearing_deg)) <= 45.0, (start, goal)


# --- what each world recreates ---------------------------------------------------------


def test_parallel_walls_one_start_in_the_corridor_one_outside() -> None:
    doc = load_doc("parallel_walls")
    assert len(doc["starts"]) == 2 and len(doc["goals"]) == 1
    (a, goal), (b, _) = scenarios(doc)
    length = math.dist(xy(a), xy(goal))
    s = np.linspace(0.0, 1.0, 400)
    line_x, line_y = a["x"] + s * (goal["x"] - a["x"]), a["y"] + s * (goal["y"] - a["y"])
    assert float(np.min(clearance(doc, line_x, line_y))) > ROBOT_RADIUS_M
    middle = (0.5 * (a["x"] + goal["x"]), 0.5 * (a["y"] + goal["y"]))
    across = math.atan2(goal["y"] - a["y"], goal["x"] - a["x"]) + math.pi / 2
    # Start A's line runs between the walls: walls within 2 m on both sides of its middle.
    assert ray_clear_m(doc, middle, across, 2.0) < 2.0
    assert ray_clear_m(doc, middle, across + math.pi, 2.0) < 2.0
    assert length > 10.0
    assert first_hit(doc, xy(b), xy(goal)) is not None, "start B must have a wall in the way"


def test_cluttered_has_a_dozen_mixed_obstacles_in_the_way_with_room_between() -> None:
    doc = load_doc("cluttered")
    obstacles = doc["obstacles"]
    assert 10 <= len(obstacles) <= 15
    assert {"circle", "rectangle", "polygon"} <= {ob["type"] for ob in obstacles}
    assert 2 <= len(doc["starts"]) <= 3
    for start, goal in scenarios(doc):
        assert first_hit(doc, xy(start), xy(goal)) is not None, start["name"]
    gaps = [gap_m(a, b) for i, a in enumerate(obstacles) for b in obstacles[i + 1 :]]
    assert min(gaps) >= 1.0


def test_u_trap_catches_a_robot_driving_straight_at_the_goal() -> None:
    doc = load_doc("u_trap")
    [(start, goal)] = scenarios(doc)
    a, b = xy(start), xy(goal)
    hit_m = first_hit(doc, a, b)
    assert hit_m is not None and hit_m > 5.0, "the U must be a few metres in front of the start"
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    inside = (a[0] + (hit_m - 1.0) * math.cos(heading), a[1] + (hit_m - 1.0) * math.sin(heading))
    # One metre short of the closed end, walls within sonar range (5 m) on both sides.
    assert ray_clear_m(doc, inside, heading + math.pi / 2, 5.0) < 5.0
    assert ray_clear_m(doc, inside, heading - math.pi / 2, 5.0) < 5.0
    dist, _ = shortest_paths("u_trap", a)
    assert float(dist[_cell("u_trap", *b)]) > 1.2 * math.dist(a, b)


def test_double_walls_are_passed_on_both_sides() -> None:
    doc = load_doc("double_walls")
    assert len(doc["scenarios"]) == 2
    for start, goal in scenarios(doc):
        a, b = np.asarray(xy(start)), np.asarray(xy(goal))
        assert first_hit(doc, xy(start), xy(goal)) is not None
        path = path_points("double_walls", xy(start), xy(goal))
        u = (b - a) / np.linalg.norm(b - a)
        lateral = (path[:, 0] - a[0]) * -u[1] + (path[:, 1] - a[1]) * u[0]
        assert lateral.max() > 1.0 and lateral.min() < -1.0, "a slalom swerves both ways"


def test_the_two_mazes_share_a_layout_with_goals_in_the_middle_and_a_corner() -> None:
    middle, corner = load_doc("maze_middle"), load_doc("maze_corner")
    assert middle["obstacles"] == corner["obstacles"]
    assert middle["bounds"] == corner["bounds"]
    b = middle["bounds"]
    centre = (0.5 * (b["xmin"] + b["xmax"]), 0.5 * (b["ymin"] + b["ymax"]))
    assert all(math.dist(xy(g), centre) <= 1.0 for g in middle["goals"])
    corners = [(x, y) for x in (b["xmin"], b["xmax"]) for y in (b["ymin"], b["ymax"])]
    assert all(min(math.dist(xy(g), c) for c in corners) <= 2.5 for g in corner["goals"])
    for name, doc in (("maze_middle", middle), ("maze_corner", corner)):
        for start, goal in scenarios(doc):
            dist, _ = shortest_paths(name, xy(start))
            path_m = float(dist[_cell(name, *xy(goal))])
            assert path_m > 1.2 * math.dist(xy(start), xy(goal)), (name, start["name"])
            assert first_hit(doc, xy(start), xy(goal)) is not None


def test_rooms_and_office_block_the_direct_line() -> None:
    for name in ("rooms", "autolab16", "narrow_passages"):
        doc = load_doc(name)
        for start, goal in scenarios(doc):
            assert first_hit(doc, xy(start), xy(goal)) is not None, (name, start["name"])


def test_autolab16_matches_the_stage_run() -> None:
    doc = load_doc("autolab16")
    assert doc["robot"] == "p3at"
    assert doc["bounds"] == {"xmin": -8, "ymin": -8, "xmax": 8, "ymax": 8}
    [(start, goal)] = scenarios(doc)
    assert (start["x"], start["y"], start["heading_deg"]) == (-5, -5, 45)
    assert (goal["x"], goal["y"]) == (5, 5)


@pytest.mark.parametrize("name", ["u_trap", "autolab16"])
def test_four_access_points_near_the_corners(name: str) -> None:
    doc = load_doc(name)
    aps, b = doc["access_points"], doc["bounds"]
    assert len(aps) == 4
    assert all((ap["p0_dbm"], ap["gamma"], ap["sigma_db"]) == (-25, 2, 3) for ap in aps)
    corners = [(x, y) for x in (b["xmin"], b["xmax"]) for y in (b["ymin"], b["ymax"])]
    nearest = {min(range(4), key=lambda k: math.dist(xy(ap), corners[k])) for ap in aps}
    assert nearest == {0, 1, 2, 3}, "one access point per corner"
    assert all(min(math.dist(xy(ap), c) for c in corners) <= 3.0 for ap in aps)


# --- the loader, once it exists --------------------------------------------------------


def _loader() -> Callable[[Path], Any] | None:
    for module_name in ("core.maps", "core.maps.jsonfmt"):
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        fn = getattr(module, "load_map_json", None)
        if callable(fn):
            return fn  # type: ignore[no-any-return]
    return None


@pytest.mark.parametrize("name", BUILTIN)
def test_the_loader_reads_each_world_as_written(name: str) -> None:
    load = _loader()
    if load is None:
        pytest.skip("core.maps.load_map_json is not available yet")
    check_loader_agrees(name, load)


def check_loader_agrees(name: str, load: Callable[[Path], Any]) -> None:
    """The loaded map holds exactly what ``maps/<name>.json`` says."""
    doc, m = load_doc(name), load(MAPS_DIR / f"{name}.json")
    assert m.name == doc["name"] and m.robot == doc["robot"]
    assert m.boundary_walls == doc["boundary_walls"]
    bounds = doc["bounds"]
    assert (m.bounds.xmin_m, m.bounds.ymin_m, m.bounds.xmax_m, m.bounds.ymax_m) == (
        bounds["xmin"], bounds["ymin"], bounds["xmax"], bounds["ymax"],
    )  # fmt: skip
    assert [o.id for o in m.obstacles] == [ob["id"] for ob in doc["obstacles"]]
    for o, ob in zip(m.obstacles, doc["obstacles"], strict=True):
        if ob["type"] == "circle":
            assert o.kind == "circle" and o.radius_m == ob["radius_m"]
            assert tuple(o.points[0]) == tuple(ob["center"])
        elif ob["type"] == "polyline":
            assert o.kind == "polyline" and o.thickness_m == ob.get("thickness_m", 0.1)
            assert [tuple(p) for p in o.points] == [tuple(p) for p in ob["points"]]
        else:
            assert o.kind == "polygon"
            assert sorted(map(tuple, o.points)) == sorted(map(tuple, _outline(ob)))
    assert [(s.name, s.x_m, s.y_m) for s in m.starts] == [
        (s["name"], s["x"], s["y"]) for s in doc["starts"]
    ]
    for s, sd in zip(m.starts, doc["starts"], strict=True):
        assert s.heading_rad == pytest.approx(math.radians(sd["heading_deg"]))
    assert [(g.name, g.x_m, g.y_m) for g in m.goals] == [
        (g["name"], g["x"], g["y"]) for g in doc["goals"]
    ]
    assert [(sc.start, sc.goal) for sc in m.scenarios] == [
        (sc["start"], sc["goal"]) for sc in doc["scenarios"]
    ]
    assert [(a.name, a.x_m, a.y_m, a.p0_dbm, a.gamma, a.sigma_db) for a in m.access_points] == [
        (a["name"], a["x"], a["y"], a["p0_dbm"], a["gamma"], a["sigma_db"])
        for a in doc["access_points"]
    ]
