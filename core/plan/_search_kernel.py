"""A* over a cost grid as one compiled loop (numba), with the same code runnable in Python.

``astar_cost(cost, start_r, start_c, goal_r, goal_c, max_expansions)`` searches 8-connected
moves; a move of ``l`` cells (1 or sqrt 2) between cells ``a`` and ``b`` costs
``l · (cost[a] + cost[b]) / 2``; a non-finite cost is impassable and a diagonal move needs
both cells it passes between to be passable (no corner cutting). The heuristic is the octile
distance times the minimum cell cost 1: admissible and consistent, so the path is a cheapest
one. ``heuristic_weight`` w > 1 is weighted A*: far fewer expansions, a path costing at most
w times the cheapest. Returns the path's cells (k x 2, start first) and its cost in cell
lengths, or an empty array and ``inf`` when the goal cannot be reached within
``max_expansions``.

``dijkstra_cost(cost, sources, cell_m)`` is the same search without a goal from many sources
at once: every cell's cheapest cost in metres (the move costs above times ``cell_m``) to the
nearest source, ``inf`` where none reaches (hybrid A*'s heuristic).

The open list is a binary heap in flat arrays; stale entries are skipped when popped (lazy
deletion), so no decrease-key is needed. The compiled kernels release the interpreter lock
(``nogil``): a plan on the planner's worker thread does not stall the control loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt

from core.types import FloatArray

__all__ = [
    "COMPILED",
    "DIJKSTRA_COMPILED",
    "SMOOTH_COMPILED",
    "astar_cost",
    "dijkstra_cost",
    "segment_cost",
    "smooth_indices",
    "warm_up",
]

IntArray = npt.NDArray[np.int64]
SQRT2 = math.sqrt(2.0)


def heap_pop(heap_f: FloatArray, heap_i: IntArray, size: int) -> int:
    """Remove the minimum of a binary heap of ``size`` entries (keys ``heap_f``, items
    ``heap_i``) and return its item; the heap then has ``size - 1`` entries."""
    cur = int(heap_i[0])
    size -= 1
    if size > 0:
        last_f = heap_f[size]
        last_i = heap_i[size]
        k = 0
        while True:
            child = 2 * k + 1
            if child >= size:
                break
            if child + 1 < size and heap_f[child + 1] < heap_f[child]:
                child += 1
            if heap_f[child] >= last_f:
                break
            heap_f[k] = heap_f[child]
            heap_i[k] = heap_i[child]
            k = child
        heap_f[k] = last_f
        heap_i[k] = last_i
    return cur


def heap_push(
    heap_f: FloatArray, heap_i: IntArray, size: int, key: float, item: int
) -> tuple[FloatArray, IntArray]:
    """Add ``item`` with ``key`` to a heap of ``size`` entries; returns the arrays, grown
    (doubled) when they were full."""
    if size == heap_f.shape[0]:
        nf = np.empty(2 * size, dtype=np.float64)
        ni = np.empty(2 * size, dtype=np.int64)
        nf[:size] = heap_f[:size]
        ni[:size] = heap_i[:size]
        heap_f = nf
        heap_i = ni
    k = size
    while k > 0:
        par = (k - 1) // 2
        if heap_f[par] <= key:
            break
        heap_f[k] = heap_f[par]
        heap_i[k] = heap_i[par]
        k = par
    heap_f[k] = key
    heap_i[k] = item
    return heap_f, heap_i


def astar_cost(
    cost: FloatArray,
    start_r: int,
    start_c: int,
    goal_r: int,
    goal_c: int,
    max_expansions: int,
    heuristic_weight: float = 1.0,
) -> tuple[IntArray, float]:
    rows, cols = cost.shape
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    heap_f = np.empty(cap, dtype=np.float64)
    heap_i = np.empty(cap, dtype=np.int64)
    size = 0
    dr8 = np.array([0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)
    dc8 = np.array([1, 0, -1, 0, 1, -1, 1, -1], dtype=np.int64)
    step8 = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])
    s = start_r * cols + start_c
    goal = goal_r * cols + goal_c
    g[s] = 0.0
    # push start
    heap_f[0] = 0.0
    heap_i[0] = s
    size = 1
    expansions = 0
    found = False
    while size > 0:
        # pop the minimum
        cur = heap_pop(heap_f, heap_i, size)
        size -= 1
        if closed[cur]:
            continue
        if cur == goal:
            found = True
            break
        closed[cur] = True
        expansions += 1
        if expansions > max_expansions:
            break
        r = cur // cols
        c = cur - r * cols
        gc = g[cur]
        cc = cost[r, c]
        for m in range(8):
            nr = r + dr8[m]
            nc = c + dc8[m]
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                continue
            cn = cost[nr, nc]
            if not math.isfinite(cn):
                continue
            if m >= 4 and not (
                math.isfinite(cost[r + dr8[m], c]) and math.isfinite(cost[r, c + dc8[m]])
            ):
                continue
            nxt = nr * cols + nc
            if closed[nxt]:
                continue
            new = gc + step8[m] * 0.5 * (cc + cn)
            if new < g[nxt]:
                g[nxt] = new
                parent[nxt] = cur
                ar = abs(nr - goal_r)
                ac = abs(nc - goal_c)
                h = heuristic_weight * ((SQRT2 - 1.0) * min(ar, ac) + max(ar, ac))
                heap_f, heap_i = heap_push(heap_f, heap_i, size, new + h, nxt)
                size += 1
    if not found:
        return np.empty((0, 2), dtype=np.int64), math.inf
    length = 1
    cur = goal
    while cur != s:
        cur = parent[cur]
        length += 1
    out = np.empty((length, 2), dtype=np.int64)
    cur = goal
    for k in range(length - 1, -1, -1):
        out[k, 0] = cur // cols
        out[k, 1] = cur - (cur // cols) * cols
        cur = parent[cur]
    return out, g[goal]


def dijkstra_cost(cost: FloatArray, sources: IntArray, cell_m: float) -> FloatArray:
    rows, cols = cost.shape
    n = rows * cols
    dist = np.full(n, np.inf)
    closed = np.zeros(n, dtype=np.bool_)
    cap = max(1024, 2 * sources.shape[0])
    heap_f = np.empty(cap, dtype=np.float64)
    heap_i = np.empty(cap, dtype=np.int64)
    size = 0
    dr8 = np.array([0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)
    dc8 = np.array([1, 0, -1, 0, 1, -1, 1, -1], dtype=np.int64)
    step8 = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])
    for k in range(sources.shape[0]):
        src = sources[k]
        if dist[src] == 0.0:
            continue
        dist[src] = 0.0
        heap_f[size] = 0.0  # all keys are 0: the heap order holds as they are
        heap_i[size] = src
        size += 1
    while size > 0:
        cur = heap_pop(heap_f, heap_i, size)
        size -= 1
        if closed[cur]:
            continue
        closed[cur] = True
        r = cur // cols
        c = cur - r * cols
        dc = dist[cur]
        cc = cost[r, c]
        for m in range(8):
            nr = r + dr8[m]
            nc = c + dc8[m]
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                continue
            cn = cost[nr, nc]
            if not math.isfinite(cn):
                continue
            if m >= 4 and not (
                math.isfinite(cost[r + dr8[m], c]) and math.isfinite(cost[r, c + dc8[m]])
            ):
                continue
            nxt = nr * cols + nc
            if closed[nxt]:
                continue
            new = dc + (0.5 * (cell_m * step8[m])) * (cc + cn)
            if new < dist[nxt]:
                dist[nxt] = new
                heap_f, heap_i = heap_push(heap_f, heap_i, size, new, nxt)
                size += 1
    return dist.reshape(rows, cols)


def segment_cost(
    cost: FloatArray,
    x0: float,
    y0: float,
    cell_m: float,
    ax: float,
    ay: float,
    bx: float,
    by: float,
) -> float:
    """Cost of the straight segment a-b: the mean cell cost over samples every quarter cell
    times its length; ``inf`` when a sample is lethal or leaves the grid."""
    rows, cols = cost.shape
    length = math.hypot(bx - ax, by - ay)
    n = max(1, math.ceil(length / (0.25 * cell_m)))
    total = 0.0
    for k in range(n + 1):
        t = k / n
        c = math.floor((ax + t * (bx - ax) - x0) / cell_m)
        r = math.floor((ay + t * (by - ay) - y0) / cell_m)
        if r < 0 or r >= rows or c < 0 or c >= cols:
            return math.inf
        v = cost[r, c]
        if not math.isfinite(v):
            return math.inf
        total += v
    return total / (n + 1) * length


def smooth_indices(
    cost: FloatArray, x0: float, y0: float, cell_m: float, points: FloatArray, max_points: int
) -> IntArray:
    """Indices of the points a taut path keeps (see :mod:`core.plan.search`): from each kept
    point, the farthest later one (scanning forward, at most ``max_points`` on) whose
    straight segment costs no more than the stretch it replaces. The first and last
    segments may touch lethal cells (a snapped robot or goal): they count as 1e9."""
    n = points.shape[0]
    cum = np.zeros(n)
    for i in range(n - 1):
        seg = segment_cost(
            cost, x0, y0, cell_m, points[i, 0], points[i, 1], points[i + 1, 0], points[i + 1, 1]
        )
        cum[i + 1] = cum[i] + min(seg, 1e9)
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        j = i + 1
        while j < n - 1 and j - i < max_points:
            short = segment_cost(
                cost, x0, y0, cell_m, points[i, 0], points[i, 1], points[j + 1, 0], points[j + 1, 1]
            )
            if short > cum[j + 1] - cum[i] + 1e-9:
                break
            j += 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


SearchFn = Callable[[FloatArray, int, int, int, int, int, float], tuple[IntArray, float]]
SmoothFn = Callable[[FloatArray, float, float, float, FloatArray, int], IntArray]
DijkstraFn = Callable[[FloatArray, IntArray, float], FloatArray]


def _compile() -> tuple[SearchFn | None, SmoothFn | None, DijkstraFn | None]:
    try:
        import numba
    except ImportError:
        return None, None, None
    jit = numba.njit(cache=True, nogil=True)
    global segment_cost, heap_pop, heap_push  # the compiled kernels call compiled helpers
    plain_segment = segment_cost
    segment_cost = jit(plain_segment)
    inline = numba.njit(cache=True, nogil=True, inline="always")  # as fast as written out
    heap_pop = inline(heap_pop)
    heap_push = inline(heap_push)
    smooth = cast(SmoothFn, jit(smooth_indices))
    return cast(SearchFn, jit(astar_cost)), smooth, cast(DijkstraFn, jit(dijkstra_cost))


COMPILED, SMOOTH_COMPILED, DIJKSTRA_COMPILED = _compile()


def warm_up() -> None:
    """Load (or compile) A*, the smoother and the Dijkstra sweep on a 3x3 grid, in this
    process, so no control cycle pays for it (a no-op without numba)."""
    if COMPILED is None or SMOOTH_COMPILED is None or DIJKSTRA_COMPILED is None:
        return
    cost = np.ones((3, 3))
    COMPILED(cost, 0, 0, 2, 2, 100, 1.0)
    SMOOTH_COMPILED(cost, 0.0, 0.0, 1.0, np.array([[0.5, 0.5], [1.5, 1.5], [2.5, 2.5]]), 60)
    DIJKSTRA_COMPILED(cost, np.array([8], dtype=np.int64), 1.0)
