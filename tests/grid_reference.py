"""A brute-force reference for the grid planners' tests: cheapest cost to every cell.

Repeated relaxation over the planners' moves (8 neighbours, no corner cutting: a diagonal
needs both cells it passes between to be passable), where a move of length ``l`` (1 or
sqrt 2) between cells ``a`` and ``b`` costs ``l · (cost[a] + cost[b]) / 2`` and a non-finite
cost is impassable. With every passable cell costing 1 it is the plain shortest path in
cell lengths.
"""

from __future__ import annotations

import math

import numpy as np

SQRT2 = math.sqrt(2.0)


def cheapest_costs(cost: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    rows, cols = cost.shape
    passable = np.isfinite(cost)
    dist = np.full(cost.shape, math.inf)
    dist[start] = 0.0
    changed = True
    while changed:
        changed = False
        for r in range(rows):
            for c in range(cols):
                if not passable[r, c] or dist[r, c] == math.inf:
                    continue
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        nr, nc = r + dr, c + dc
                        if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols):
                            continue
                        if not passable[nr, nc]:
                            continue
                        if dr and dc and not (passable[r + dr, c] and passable[r, c + dc]):
                            continue
                        step = SQRT2 if dr and dc else 1.0
                        new = dist[r, c] + step * 0.5 * (cost[r, c] + cost[nr, nc])
                        if new < dist[nr, nc] - 1e-12:
                            dist[nr, nc] = new
                            changed = True
    return dist


def shortest_cells(occupied: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Shortest path length (cells) to every cell of an occupancy grid."""
    return cheapest_costs(np.where(occupied, math.inf, 1.0), start)
