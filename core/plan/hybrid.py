"""Hybrid A*: a path a car-like robot can drive, planned on a costmap (Dolgov et al. 2008).

Costmap: ``cost[row, col]``, row along world y, column along world x, square cells of
``cell_m``, cell (0, 0)'s lower-left corner at ``origin_xy_m``. ``math.inf`` is lethal (the
reference point may not be there: obstacles come inflated by the robot's inscribed radius);
finite values >= 1 are traversal costs per metre (1 = free).

State: ``(x_m, y_m, heading_rad)`` of the robot's reference point (the rear axle of the car),
world frame (x east, y north, heading counter-clockwise from +x). The search keeps continuous
states but closes one per key ``(row, col, heading bin)``, with ``heading_bins`` bins of
``2 pi / heading_bins`` centred on multiples of it.

Motion primitives: arcs of length ``step = step_cells * cell_m`` at curvature
``kappa = f / R`` for each steering fraction ``f`` (left positive, ``R = min_turn_radius_m``,
so ``|kappa| <= 1 / R`` by construction), driven forward (``d = +1``) or, when allowed, in
reverse (``d = -1``). With the signed arc length ``sigma = d * s``, ``0 <= s <= step``:

    theta(s) = theta0 + kappa * sigma
    x(s) = x0 + (sin theta(s) - sin theta0) / kappa
    y(s) = y0 - (cos theta(s) - cos theta0) / kappa
    (kappa = 0: x(s) = x0 + sigma * cos theta0, y(s) = y0 + sigma * sin theta0)

which is the bicycle model ``theta' = v * tan(gamma) / L`` with the steering held, ``kappa =
tan(gamma) / L``. Each primitive is sampled at equal spacing of at most half a cell (and at most
``sample_m``); it is rejected when a sample, or the point ``check_offset_m`` ahead of a sample
along its heading (e.g. the car's body centre, ``body_offset_m``), leaves the grid or falls on a
lethal cell. Its cost is ``sum(cost at samples) * spacing``, times ``turn_cost_factor`` when
``kappa != 0`` and ``reverse_cost_factor`` in reverse, plus ``switch_direction_cost_m`` at a cusp.

Search: A* over the keys, ties broken toward the smaller heuristic (deeper nodes); the heuristic
is ``heuristic_weight * max(Euclidean distance - goal_tolerance_m, D)`` with ``D`` the cost-
weighted 8-connected Dijkstra distance (no corner cutting) from the goal region over non-lethal
cells, computed once per call with :mod:`scipy.sparse.csgraph` ("holonomic with obstacles").
Cells ``D`` cannot reach are pruned, so a walled-off goal gives ``None`` at once. The default
weight 1.2 (weighted A*: trades up to ~20 % of path cost for speed) avoids the plateau weight 1
meets in open space, where thousands of near-equal poses tie. A node within the goal tolerance
ends the search; past ``max_expansions`` it gives up (returning a pending shot if there is one).

Analytic expansion: every ``shot_every`` expansions, the shortest turn-then-straight paths to the
goal point (Dubins "CS" paths with a free final heading: an arc at ``R``, left or right, forward
or in reverse when allowed, then a straight) are tried cheapest first; the first collision-free
one, costed on the grid like a primitive, enters the open list as a terminal node, and the search
ends when a terminal node pops first (so a cheap detour by the search beats a costly shot). Not
the full Reeds-Shepp set: a goal inside a turning circle has no such shot; the search carries on.

Output: poses about every ``sample_m`` along the path (every one of them a collision-checked
sample; cusps and the end are kept), each with the direction of travel arriving at it (+1
forward, -1 reverse; the start takes the first move's).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.plan._search_kernel import DIJKSTRA_COMPILED, dijkstra_cost
from core.types import FloatArray, wrap_angle

__all__ = ["HybridParams", "HybridPath", "plan_hybrid"]

IntArray = npt.NDArray[np.intp]
Pose = tuple[float, float, float]
# One stretch of the path: sample x, y, heading (arrays), direction, spacing between samples.
_Piece = tuple[FloatArray, FloatArray, FloatArray, int, float]


@dataclass(frozen=True, slots=True)
class HybridParams:
    """Search settings; lengths in metres, costs in cost-metres (cost 1 for 1 m of free cell)."""

    heading_bins: int = 72
    step_cells: float = 1.5
    steering_fractions: tuple[float, ...] = (1.0, 0.5, 0.0, -0.5, -1.0)
    allow_reverse: bool = True
    reverse_cost_factor: float = 2.0
    switch_direction_cost_m: float = 1.0
    turn_cost_factor: float = 1.05
    goal_tolerance_m: float = 0.3
    max_expansions: int = 20_000
    shot_every: int = 10
    obstacle_heuristic: bool = True
    heuristic_weight: float = 1.2
    check_offset_m: float = 0.0
    sample_m: float = 0.1

    def __post_init__(self) -> None:
        fractions = self.steering_fractions
        counts = (self.max_expansions, self.shot_every, self.switch_direction_cost_m)
        tolerances = (self.goal_tolerance_m, self.heuristic_weight)
        rules = {
            "heading_bins >= 4": self.heading_bins >= 4,
            "step_cells, sample_m > 0": min(self.step_cells, self.sample_m) > 0.0,
            "steering_fractions in [-1, 1]": bool(fractions) and max(map(abs, fractions)) <= 1,
            "cost factors >= 1": min(self.reverse_cost_factor, self.turn_cost_factor) >= 1.0,
            "goal_tolerance_m, heuristic_weight >= 0": min(tolerances) >= 0,
            "max_expansions, shot_every, switch cost >= 0": min(counts) >= 0,
        }
        broken = [rule for rule, ok in rules.items() if not ok]
        if broken:
            raise ValueError(f"HybridParams: need {'; '.join(broken)}")


@dataclass(frozen=True, slots=True)
class HybridPath:
    """A drivable path: poses (x_m, y_m, heading_rad) from start to goal, ~every sample_m."""

    poses: tuple[Pose, ...]
    directions: tuple[int, ...]
    length_m: float
    expansions: int


class _Grid:
    """The costmap padded by a border of lethal cells, flattened."""

    __slots__ = ("cell_m", "cols", "flat", "ox", "oy", "rows")

    def __init__(self, cost: FloatArray, origin_xy_m: tuple[float, float], cell_m: float) -> None:
        self.flat: FloatArray = np.pad(cost, 1, constant_values=math.inf).ravel()
        self.rows, self.cols = cost.shape[0] + 2, cost.shape[1] + 2
        self.ox, self.oy = float(origin_xy_m[0]), float(origin_xy_m[1])
        self.cell_m = cell_m

    def index(self, x_m: FloatArray, y_m: FloatArray) -> IntArray:
        """Flat cell indices; points off the grid land on the (lethal) padding."""
        col = np.floor((x_m - self.ox) / self.cell_m) + 1.0
        row = np.floor((y_m - self.oy) / self.cell_m) + 1.0
        col = np.minimum(np.maximum(col, 0.0), self.cols - 1.0)
        row = np.minimum(np.maximum(row, 0.0), self.rows - 1.0)
        result: IntArray = (row * self.cols + col).astype(np.intp)
        return result


def _spacing_count(length_m: float, max_spacing_m: float) -> int:
    return max(1, math.ceil(length_m / max_spacing_m - 1e-9))


class _Primitives:
    """Samples of every primitive in the frame of its start pose, arrays of shape (P, n)."""

    __slots__ = ("direction", "dth", "dx", "dy", "factor", "off_dx", "off_dy", "spacing_m")

    def __init__(self, p: HybridParams, cell_m: float, radius_m: float) -> None:
        step_m = p.step_cells * cell_m
        n = _spacing_count(step_m, min(0.5 * cell_m, p.sample_m))
        dirs = (1, -1) if p.allow_reverse else (1,)
        moves = [(f / radius_m, d) for f in p.steering_fractions for d in dirs]
        arcs = [_arc(0.0, 0.0, 0.0, k, d, step_m, n) for k, d in moves]
        self.dx: FloatArray = np.array([a[0] for a in arcs])
        self.dy: FloatArray = np.array([a[1] for a in arcs])
        self.dth: FloatArray = np.array([a[2] for a in arcs])
        self.off_dx: FloatArray = self.dx + p.check_offset_m * np.cos(self.dth)
        self.off_dy: FloatArray = self.dy + p.check_offset_m * np.sin(self.dth)
        self.direction = tuple(d for _, d in moves)
        turn, rev = p.turn_cost_factor, p.reverse_cost_factor
        self.factor = np.array([(turn if k else 1.0) * (1.0 if d > 0 else rev) for k, d in moves])
        self.spacing_m = step_m / n

    def samples(self, x: float, y: float, th: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        c, s = math.cos(th), math.sin(th)
        return x + c * self.dx - s * self.dy, y + s * self.dx + c * self.dy, th + self.dth

    def offset_points(self, x: float, y: float, th: float) -> tuple[FloatArray, FloatArray]:
        c, s = math.cos(th), math.sin(th)
        return x + c * self.off_dx - s * self.off_dy, y + s * self.off_dx + c * self.off_dy


def _cost_to_goal(
    cost: FloatArray,
    origin_xy_m: tuple[float, float],
    cell_m: float,
    goal: tuple[float, float],
    tolerance_m: float,
) -> FloatArray | None:
    """Cost-weighted 8-connected distance from the goal region to every cell; None if empty."""
    rows, cols = cost.shape
    finite = np.isfinite(cost)
    xc = origin_xy_m[0] + (np.arange(cols) + 0.5) * cell_m
    yc = origin_xy_m[1] + (np.arange(rows) + 0.5) * cell_m
    near = np.hypot(xc[None, :] - goal[0], yc[:, None] - goal[1]) <= tolerance_m
    gr = math.floor((goal[1] - origin_xy_m[1]) / cell_m)
    gc = math.floor((goal[0] - origin_xy_m[0]) / cell_m)
    if 0 <= gr < rows and 0 <= gc < cols:
        near[gr, gc] = True
    sources = np.flatnonzero(near & finite).astype(np.int64)
    if sources.size == 0:
        return None
    search = DIJKSTRA_COMPILED or dijkstra_cost
    return search(np.ascontiguousarray(cost, dtype=np.float64), sources, float(cell_m))


def _arc(x: float, y: float, th: float, kappa: float, d: int, length_m: float, n: int) -> _Piece:
    """``n`` equally spaced samples (excluding the start) of one arc, world frame."""
    sig = d * length_m * np.arange(1, n + 1) / n
    ths = th + kappa * sig
    if kappa == 0.0:
        xs, ys = x + sig * math.cos(th), y + sig * math.sin(th)
    else:
        xs = x + (np.sin(ths) - math.sin(th)) / kappa
        ys = y - (np.cos(ths) - math.cos(th)) / kappa
    return xs, ys, ths, d, length_m / n


def _shot(
    grid: _Grid,
    pose: Pose,
    arrive_dir: int,
    goal: tuple[float, float],
    radius_m: float,
    p: HybridParams,
    max_spacing_m: float,
) -> tuple[float, list[_Piece]] | None:
    """The cost and samples of a collision-free turn-then-straight path to the goal, if any.

    Candidates are tried cheapest first by length (turn, reverse and cusp factors applied);
    the first collision-free one is costed on the grid.
    """
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    gx, gy = goal[0] - x, goal[1] - y
    lx, ly = c * gx + s * gy, -s * gx + c * gy  # goal in the robot frame
    options = []
    for sx in (1, -1) if p.allow_reverse else (1,):
        rev = 1.0 if sx > 0 else p.reverse_cost_factor
        cusp = p.switch_direction_cost_m if arrive_dir and sx != arrive_dir else 0.0
        for sy in (1, -1):
            # Mirrored so that the turn is a forward left one about the centre (0, R).
            mx, my = sx * lx, sy * ly - radius_m
            dist_m = math.hypot(mx, my)
            if dist_m < radius_m:
                continue
            straight_m = math.sqrt(dist_m * dist_m - radius_m * radius_m)
            turn = math.atan2(my, mx) + 0.5 * math.pi - math.atan2(straight_m, radius_m)
            turn %= 2.0 * math.pi
            turn_m = 0.0 if turn > 2.0 * math.pi - 1e-9 else radius_m * turn
            est = (turn_m * p.turn_cost_factor + straight_m) * rev + cusp
            options.append((est, -sx, -sy, turn_m, straight_m, rev, cusp))
    off = p.check_offset_m
    for _, nsx, nsy, turn_m, straight_m, rev, cusp in sorted(options):
        pieces: list[_Piece] = []
        total, at = cusp, pose
        for kappa, length_m in ((-nsy / radius_m, turn_m), (0.0, straight_m)):
            if length_m <= 0.0:
                continue
            piece = _arc(*at, kappa, -nsx, length_m, _spacing_count(length_m, max_spacing_m))
            xs, ys, ths, _, spacing_m = piece
            factor = rev * (p.turn_cost_factor if kappa else 1.0)
            total += factor * spacing_m * float(grid.flat[grid.index(xs, ys)].sum())
            ahead = grid.index(xs + off * np.cos(ths), ys + off * np.sin(ths))
            if off and np.isinf(grid.flat[ahead]).any():
                total = math.inf
            if math.isinf(total):
                break
            pieces.append(piece)
            at = (float(xs[-1]), float(ys[-1]), float(ths[-1]))
        if pieces and math.isfinite(total):
            return total, pieces
    return None


def _build_path(
    chain: list[tuple[Pose, int]],
    start: Pose,
    prims: _Primitives,
    shot: list[_Piece] | None,
    sample_m: float,
    expansions: int,
) -> HybridPath:
    """Resample the checked samples of the chain (parent pose, primitive) and the shot."""
    pieces: list[_Piece] = []
    for (x, y, th), k in chain:
        xs, ys, ths = prims.samples(x, y, th)
        pieces.append((xs[k], ys[k], ths[k], prims.direction[k], prims.spacing_m))
    pieces.extend(shot or [])
    pts: list[Pose] = [start]
    dirs: list[int] = []
    arc_m: list[float] = [0.0]
    for xs, ys, ths, d, spacing_m in pieces:
        for xi, yi, ti in zip(xs.tolist(), ys.tolist(), ths.tolist(), strict=True):
            pts.append((xi, yi, wrap_angle(ti)))
            dirs.append(d)
            arc_m.append(arc_m[-1] + spacing_m)
    dirs.insert(0, dirs[0] if dirs else 1)
    keep = [0]
    last = len(pts) - 1
    for i in range(1, last + 1):
        cusp = i < last and dirs[i + 1] != dirs[i]
        if i == last or cusp or arc_m[i + 1] - arc_m[keep[-1]] > sample_m + 1e-9:
            keep.append(i)
    return HybridPath(
        tuple(pts[i] for i in keep), tuple(dirs[i] for i in keep), arc_m[-1], expansions
    )


def plan_hybrid(
    cost: FloatArray,
    origin_xy_m: tuple[float, float],
    cell_m: float,
    start: tuple[float, float, float],
    goal_xy_m: tuple[float, float],
    min_turn_radius_m: float,
    params: HybridParams | None = None,
) -> HybridPath | None:
    """A drivable path from ``start`` (x_m, y_m, heading_rad) to within the goal tolerance.

    ``None`` when no path exists or the search runs past ``max_expansions`` (see the module).
    """
    p = params or HybridParams()
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2 or cost.size == 0:
        raise ValueError(f"cost must be a non-empty 2-D array, got shape {cost.shape}")
    if np.isnan(cost).any() or (cost < 1.0).any():
        raise ValueError("cost values must be >= 1 (math.inf for lethal cells)")
    if not (cell_m > 0.0 and min_turn_radius_m > 0.0):
        raise ValueError("cell_m and min_turn_radius_m must be > 0")
    grid = _Grid(cost, origin_xy_m, cell_m)
    gx, gy = float(goal_xy_m[0]), float(goal_xy_m[1])
    tol = p.goal_tolerance_m
    if p.obstacle_heuristic:
        to_goal = _cost_to_goal(cost, origin_xy_m, cell_m, (gx, gy), tol)
        if to_goal is None:
            return None
    else:
        to_goal = np.where(np.isfinite(cost), 0.0, math.inf)
    h_flat = np.pad(to_goal, 1, constant_values=math.inf).ravel()
    prims = _Primitives(p, cell_m, min_turn_radius_m)
    max_spacing_m = min(0.5 * cell_m, p.sample_m)
    bins, bin_rad = p.heading_bins, 2.0 * math.pi / p.heading_bins
    weight, switch = p.heuristic_weight, p.switch_direction_cost_m
    offset = p.check_offset_m != 0.0
    step_cost_base = prims.spacing_m * prims.factor

    x0, y0, th0 = float(start[0]), float(start[1]), wrap_angle(float(start[2]))
    i0 = int(grid.index(np.array([x0]), np.array([y0]))[0])
    if math.isinf(grid.flat[i0]) or math.isinf(h_flat[i0]):
        return None
    # Nodes: (pose, cost so far, parent, primitive from the parent, direction, key). A shot is
    # a terminal node (its pieces in ``shots``) that ends the search when it pops.
    nodes: list[tuple[Pose, float, int, int, int, int]] = []
    best: dict[int, float] = {}
    closed: set[int] = set()
    shots: dict[int, list[_Piece]] = {}
    best_shot_g, best_shot = math.inf, -1
    heap: list[tuple[float, float, int]] = []  # f, h (ties: deeper first), node
    expansions = 0

    def add(xyt: Pose, g: float, h: float, par: int, k: int, d: int, key: int) -> int:
        nodes.append((xyt, g, par, k, d, key))
        best[key] = g
        heapq.heappush(heap, (g + h, h, len(nodes) - 1))
        return len(nodes) - 1

    def finish(n: int, shot: list[_Piece] | None) -> HybridPath:
        links = []
        while nodes[n][2] >= 0:
            links.append((nodes[nodes[n][2]][0], nodes[n][3]))
            n = nodes[n][2]
        return _build_path(links[::-1], nodes[0][0], prims, shot, p.sample_m, expansions)

    add((x0, y0, th0), 0.0, 0.0, -1, -1, 0, i0 * bins + round(th0 / bin_rad) % bins)
    while heap:
        _, _, n = heapq.heappop(heap)
        if n in shots:
            return finish(nodes[n][2], shots[n])
        (x, y, th), g, _, _, arrive, key = nodes[n]
        if key in closed or g > best[key]:
            continue
        if math.hypot(x - gx, y - gy) <= tol:
            return finish(n, None)
        if expansions >= p.max_expansions:  # give up, unless a shot is waiting
            return finish(nodes[best_shot][2], shots[best_shot]) if shots else None
        closed.add(key)
        if p.shot_every and expansions % p.shot_every == 0:
            found = _shot(grid, (x, y, th), arrive, (gx, gy), min_turn_radius_m, p, max_spacing_m)
            if found is not None and g + found[0] < best_shot_g:
                best_shot_g = g + found[0]
                best_shot = add((gx, gy, 0.0), best_shot_g, 0.0, n, -1, 0, -1 - len(nodes))
                shots[best_shot] = found[1]
        expansions += 1
        xs, ys, ths = prims.samples(x, y, th)
        idx = grid.index(xs, ys)
        step_cost = grid.flat[idx].sum(axis=1) * step_cost_base
        if offset:
            ox, oy = prims.offset_points(x, y, th)
            step_cost[np.isinf(grid.flat[grid.index(ox, oy)]).any(axis=1)] = math.inf
        ends = idx[:, -1]
        ex, ey, eth = xs[:, -1].tolist(), ys[:, -1].tolist(), ths[:, -1].tolist()
        for k, (c, ie, h_cell) in enumerate(
            zip(step_cost.tolist(), ends.tolist(), h_flat[ends].tolist(), strict=True)
        ):
            if c == math.inf or h_cell == math.inf:
                continue
            child_th = wrap_angle(eth[k])
            child_key = ie * bins + round(child_th / bin_rad) % bins
            if child_key == key or child_key in closed:
                continue
            d = prims.direction[k]
            child_g = g + c + (switch if arrive and d != arrive else 0.0)
            if child_g >= min(best.get(child_key, math.inf), best_shot_g):
                continue
            h = weight * max(h_cell, math.hypot(ex[k] - gx, ey[k] - gy) - tol)
            add((ex[k], ey[k], child_th), child_g, h, n, k, d, child_key)
    return None
