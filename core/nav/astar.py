"""A* shortest paths on an inflated occupancy grid: the reference path for benchmarks.

Layout: :class:`OccupancyGrid` holds ``occupied[row, col]``, row ``i`` along world y and
column ``j`` along world x, cells of ``cell_m`` metres, cell (0, 0)'s lower-left corner at
``origin_xy_m`` (the same convention as :class:`~core.nav.grid.CertaintyGrid`).

Rasterising a map (:func:`rasterise_map`) marks a cell occupied when its centre lies inside
an obstacle or within ``inflate_m`` of one (or of the map's bounds when they are walled),
so that the robot can be planned as a point. The inflation is at least half a cell's
diagonal, which is what stops an 8-connected path from slipping diagonally through a wall
thinner than a cell.

Search (:func:`astar`): 8-connected moves costing 1 (straight) or sqrt 2 (diagonal) cells;
a diagonal move needs both cells it passes between to be free (no corner cutting). The
octile distance is the heuristic: admissible and consistent on this move set, so the
path found is a shortest one on the grid. :func:`shortest_path` plans between world points
and returns the polyline and its length in metres; with ``smooth=True`` it pulls the
polyline taut between mutually visible cells (a shorter path, still clear of the inflated
obstacles), which is closer to the true shortest path in the plane.

:func:`occupancy_from_certainty` turns a navigator's own certainty grid into an occupancy
grid, so that a reactive navigator can plan on what its sonars have seen (the thesis's
suggested A* fallback when trapped, 3.3.1).
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from core.maps.model import Map, Obstacle
from core.nav.grid import CertaintyGrid
from core.robots import RobotSpec
from core.types import BoolArray, FloatArray

__all__ = [
    "OccupancyGrid",
    "PlannedPath",
    "astar",
    "occupancy_from_certainty",
    "rasterise_map",
    "reference_path",
    "shortest_path",
]

Cell = tuple[int, int]
SQRT2 = math.sqrt(2.0)
_MOVES: tuple[tuple[int, int, float], ...] = (
    (0, 1, 1.0),
    (1, 0, 1.0),
    (0, -1, 1.0),
    (-1, 0, 1.0),
    (1, 1, SQRT2),
    (1, -1, SQRT2),
    (-1, 1, SQRT2),
    (-1, -1, SQRT2),
)


@dataclass(frozen=True, slots=True)
class OccupancyGrid:
    occupied: BoolArray
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    cell_m: float = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.occupied.shape
        return int(rows), int(cols)

    def cell_of(self, x_m: float, y_m: float) -> Cell:
        return (
            math.floor((y_m - self.origin_xy_m[1]) / self.cell_m),
            math.floor((x_m - self.origin_xy_m[0]) / self.cell_m),
        )

    def cell_centre(self, row: int, col: int) -> tuple[float, float]:
        w = self.cell_m
        return (self.origin_xy_m[0] + (col + 0.5) * w, self.origin_xy_m[1] + (row + 0.5) * w)

    def inside(self, cell: Cell) -> bool:
        rows, cols = self.shape
        return 0 <= cell[0] < rows and 0 <= cell[1] < cols

    def free(self, cell: Cell) -> bool:
        return self.inside(cell) and not bool(self.occupied[cell])

    def inflated(self, radius_m: float) -> OccupancyGrid:
        """Every cell whose centre lies within ``radius_m`` of an occupied cell's centre."""
        if radius_m <= 0.0 or not self.occupied.any():
            return self
        # Distance from each free cell centre to the nearest occupied one, in metres.
        distance_m = ndimage.distance_transform_edt(~self.occupied) * self.cell_m
        return OccupancyGrid(distance_m <= radius_m, self.origin_xy_m, self.cell_m)


@dataclass(frozen=True, slots=True)
class PlannedPath:
    """A planned path: world points (m) from start to goal, its length, the grid cells."""

    points_m: tuple[tuple[float, float], ...]
    length_m: float
    cells: tuple[Cell, ...]


def _segment_distance(
    px: FloatArray, py: FloatArray, a: tuple[float, float], b: tuple[float, float]
) -> FloatArray:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length_sq = dx * dx + dy * dy
    if length_sq == 0.0:
        t = np.zeros_like(px)
    else:
        t = np.clip(((px - ax) * dx + (py - ay) * dy) / length_sq, 0.0, 1.0)
    result: FloatArray = np.hypot(px - (ax + t * dx), py - (ay + t * dy))
    return result


def _obstacle_distance(px: FloatArray, py: FloatArray, o: Obstacle) -> FloatArray:
    """Distance (m) from points to the obstacle's body; 0 inside."""
    pts = o.points
    if o.kind == "circle":
        d: FloatArray = np.maximum(np.hypot(px - pts[0][0], py - pts[0][1]) - o.radius_m, 0.0)
        return d
    if o.kind == "polyline":
        edges = [_segment_distance(px, py, pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
        if not edges:
            return _segment_distance(px, py, pts[0], pts[0]) - 0.5 * o.thickness_m
        d = np.maximum(np.minimum.reduce(edges) - 0.5 * o.thickness_m, 0.0)
        return d
    n = len(pts)
    d = np.minimum.reduce([_segment_distance(px, py, pts[i], pts[(i + 1) % n]) for i in range(n)])
    d[_inside_polygon(px, py, pts)] = 0.0
    return d


def _inside_polygon(
    px: FloatArray, py: FloatArray, pts: tuple[tuple[float, float], ...]
) -> BoolArray:
    """Even-odd ray test vectorised over points (the rule of geometry.point_in_polygon)."""
    inside = np.zeros(px.shape, dtype=bool)
    for i in range(len(pts)):
        xa, ya = pts[i]
        xb, yb = pts[i - 1]
        if ya == yb:
            continue  # a horizontal edge never crosses the horizontal ray
        crosses = (ya > py) != (yb > py)
        x_cross = xa + (py - ya) * (xb - xa) / (yb - ya)
        inside ^= crosses & (px < x_cross)
    return inside


def rasterise_map(world_map: Map, cell_m: float = 0.1, inflate_m: float = 0.0) -> OccupancyGrid:
    """The map's bounds as an occupancy grid, obstacles grown by ``inflate_m`` (see module)."""
    if not cell_m > 0.0:
        raise ValueError(f"cell_m must be > 0, got {cell_m}")
    b = world_map.bounds
    inflate = max(inflate_m, 0.5 * SQRT2 * cell_m)
    cols = max(1, math.ceil(b.width_m / cell_m))
    rows = max(1, math.ceil(b.height_m / cell_m))
    xs = b.xmin_m + (np.arange(cols) + 0.5) * cell_m
    ys = b.ymin_m + (np.arange(rows) + 0.5) * cell_m
    occupied = np.zeros((rows, cols), dtype=bool)
    if world_map.boundary_walls:
        near_x = (xs - b.xmin_m <= inflate) | (b.xmax_m - xs <= inflate)
        near_y = (ys - b.ymin_m <= inflate) | (b.ymax_m - ys <= inflate)
        occupied |= near_y[:, None] | near_x[None, :]
    for o in world_map.obstacles:
        px_all = [p[0] for p in o.points]
        py_all = [p[1] for p in o.points]
        pad = inflate + (o.radius_m if o.kind == "circle" else 0.5 * o.thickness_m) + cell_m
        c0 = max(0, math.floor((min(px_all) - pad - b.xmin_m) / cell_m))
        c1 = min(cols, math.ceil((max(px_all) + pad - b.xmin_m) / cell_m))
        r0 = max(0, math.floor((min(py_all) - pad - b.ymin_m) / cell_m))
        r1 = min(rows, math.ceil((max(py_all) + pad - b.ymin_m) / cell_m))
        if c0 >= c1 or r0 >= r1:
            continue
        gy, gx = np.meshgrid(ys[r0:r1], xs[c0:c1], indexing="ij")
        d = _obstacle_distance(gx.ravel(), gy.ravel(), o).reshape(gx.shape)
        occupied[r0:r1, c0:c1] |= d <= inflate
    return OccupancyGrid(occupied, (b.xmin_m, b.ymin_m), cell_m)


def occupancy_from_certainty(
    grid: CertaintyGrid, certainty_min: float = 1.0, inflate_m: float = 0.0
) -> OccupancyGrid:
    """The navigator's own certainty grid as an occupancy grid, for planning on what it saw.

    Cells with certainty of at least ``certainty_min`` are obstacles, then grown by
    ``inflate_m`` (cell centre to cell centre). Unseen cells count as free: the plan is
    optimistic about what the sonars have not reached, as a reactive fallback must be.
    """
    occupied = grid.cells >= certainty_min
    base = OccupancyGrid(occupied, grid.origin_xy_m, grid.params.cell_m)
    return base.inflated(inflate_m)


def _octile(a: Cell, b: Cell) -> float:
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return (SQRT2 - 1.0) * min(dr, dc) + max(dr, dc)


def astar(grid: OccupancyGrid, start: Cell, goal: Cell) -> tuple[list[Cell], float] | None:
    """Shortest 8-connected path of free cells and its cost in cells; ``None`` if none."""
    if not (grid.free(start) and grid.free(goal)):
        return None
    occ = grid.occupied
    rows, cols = grid.shape
    g: dict[Cell, float] = {start: 0.0}
    parent: dict[Cell, Cell] = {}
    closed: set[Cell] = set()
    heap: list[tuple[float, float, Cell]] = [(_octile(start, goal), 0.0, start)]
    while heap:
        _, cost, cell = heapq.heappop(heap)
        if cell in closed:
            continue
        if cell == goal:
            path = [cell]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            path.reverse()
            return path, cost
        closed.add(cell)
        r, c = cell
        for dr, dc, step in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or occ[nr, nc]:
                continue
            if dr and dc and (occ[r + dr, c] or occ[r, c + dc]):
                continue  # no corner cutting
            nxt = (nr, nc)
            new = cost + step
            if new < g.get(nxt, math.inf):
                g[nxt] = new
                parent[nxt] = cell
                heapq.heappush(heap, (new + _octile(nxt, goal), new, nxt))
    return None


def _nearest_free(grid: OccupancyGrid, cell: Cell, max_cells: int) -> Cell | None:
    """The free cell nearest ``cell`` (breadth first, 8-connected) within ``max_cells``."""
    if grid.free(cell):
        return cell
    seen = {cell}
    queue: deque[tuple[Cell, int]] = deque([(cell, 0)])
    while queue:
        (r, c), depth = queue.popleft()
        if depth >= max_cells:
            continue
        for dr, dc, _ in _MOVES:
            nxt = (r + dr, c + dc)
            if nxt in seen or not grid.inside(nxt):
                continue
            if grid.free(nxt):
                return nxt
            seen.add(nxt)
            queue.append((nxt, depth + 1))
    return None


def _visible(grid: OccupancyGrid, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether the segment a-b stays on free cells (sampled every quarter cell)."""
    n = max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / (0.25 * grid.cell_m)))
    for k in range(n + 1):
        t = k / n
        if not grid.free(grid.cell_of(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))):
            return False
    return True


def _polyline_length(points: list[tuple[float, float]]) -> float:
    return sum(math.dist(points[i], points[i + 1]) for i in range(len(points) - 1))


def shortest_path(
    grid: OccupancyGrid,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    snap_m: float = 0.5,
    smooth: bool = False,
) -> PlannedPath | None:
    """Plan between two world points; ``None`` when no path exists.

    A start or goal on an occupied cell (a robot parked near a wall lies inside the
    inflation) snaps to the nearest free cell within ``snap_m``; the polyline still begins
    and ends at the given points.
    """
    reach = max(0, math.ceil(snap_m / grid.cell_m))
    start = _nearest_free(grid, grid.cell_of(*start_xy_m), reach)
    goal = _nearest_free(grid, grid.cell_of(*goal_xy_m), reach)
    if start is None or goal is None:
        return None
    found = astar(grid, start, goal)
    if found is None:
        return None
    cells, _ = found
    centres = [grid.cell_centre(r, c) for r, c in cells]
    points = (
        [start_xy_m, *centres[1:-1], goal_xy_m] if len(centres) > 1 else [start_xy_m, goal_xy_m]
    )
    if smooth and len(points) > 2:
        taut = [points[0]]
        i = 0
        while i < len(points) - 1:
            j = len(points) - 1
            while j > i + 1 and not _visible(grid, points[i], points[j]):
                j -= 1
            taut.append(points[j])
            i = j
        points = taut
    return PlannedPath(tuple(points), _polyline_length(points), tuple(cells))


def reference_path(
    world_map: Map,
    robot: RobotSpec,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    cell_m: float = 0.1,
    smooth: bool = True,
) -> PlannedPath | None:
    """Shortest path for a robot, obstacles inflated by its half width (inscribed radius).

    The inscribed radius keeps open every passage the robot fits through side-on, so the
    length is a lower bound on what any controller can drive: the right reference for
    success weighted by path length. (The circumscribed radius would close doors the robot
    passes in practice.)
    """
    grid = rasterise_map(world_map, cell_m, robot.half_width_m)
    return shortest_path(grid, start_xy_m, goal_xy_m, smooth=smooth)
