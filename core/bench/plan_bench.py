"""The planner's speed: a full re-plan (costmap build + search + smoothing) on a 401 x 401 grid.

The world is a 40 x 40 m office of 5 x 5 rooms (4 m each, 0.1 m walls) whose walls have one
0.9 m door each, placed by a seeded generator, plus seeded boxes as the sensed layer; the plan
runs from one corner room to the opposite one, so the search crosses the whole grid. Each
repeat builds the costmap from its layers and plans, as a re-plan in the loop does.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from core.plan.costmap import Costmap, Frame
from core.plan.params import PlanParams, load_plan_params
from core.plan.search import plan_path
from core.types import BoolArray

__all__ = ["office_grid", "replan_benchmark"]


def office_grid(cells: int = 401, rooms: int = 5, door_m: float = 0.9, seed: int = 0) -> Frame:
    """The frame of the benchmark office (see the module docstring)."""
    return Frame((0.0, 0.0), (cells, cells), 0.1)


def _office_static(frame: Frame, rooms: int, door_m: float, seed: int) -> BoolArray:
    rng = np.random.default_rng(seed)
    n = frame.shape[0]
    occ = np.zeros(frame.shape, dtype=np.bool_)
    room = (n - 1) // rooms
    door = round(door_m / frame.cell_m)
    for k in range(rooms + 1):
        occ[k * room, :] = True
        occ[:, k * room] = True
    for i in range(rooms):
        for j in range(rooms):
            r0, c0 = i * room, j * room
            if j + 1 < rooms:  # a door in the wall to the east
                at = r0 + int(rng.integers(door, room - door))
                occ[at : at + door, c0 + room] = False
            if i + 1 < rooms:  # a door in the wall to the north
                at = c0 + int(rng.integers(door, room - door))
                occ[r0 + room, at : at + door] = False
    return occ


def _boxes(frame: Frame, count: int, seed: int) -> BoolArray:
    rng = np.random.default_rng(seed + 1)
    occ = np.zeros(frame.shape, dtype=np.bool_)
    n = frame.shape[0]
    for _ in range(count):
        r, c = (int(v) for v in rng.integers(5, n - 10, size=2))
        occ[r : r + 4, c : c + 4] = True
    return occ


def _percentiles(times: list[float]) -> dict[str, float]:
    times = sorted(times)
    p99 = times[min(len(times) - 1, round(0.99 * (len(times) - 1)))]
    return {"median": round(statistics.median(times), 2), "p99": round(p99, 2)}


def replan_benchmark(
    repeats: int = 30, params: PlanParams | None = None, seed: int = 0
) -> dict[str, object]:
    """Median and p99 (ms) of re-plans; see the module docstring.

    ``replan_ms``: a re-plan as in the loop, the sensed layer changed within the sonar's
    reach (a 7 x 7 m box) of a point moving across the office, then the search;
    ``full_replan_ms``: the whole costmap rebuilt, then the search.
    """
    p = params or load_plan_params()
    frame = office_grid()
    static = _office_static(frame, 5, 0.9, seed)
    sensed = _boxes(frame, 40, seed)
    costmap = Costmap(frame, 0.2525, p, static, sensed_lethal=False)
    start, goal = (2.0, 2.0), (38.0, 38.0)

    def plan() -> float | None:
        result = plan_path(
            costmap.cost,
            frame,
            start,
            goal,
            p.snap_m,
            p.smooth,
            heuristic_weight=p.heuristic_weight,
        )
        return None if result.path is None else result.path.length_m

    costmap.build(sensed, True)
    plan()  # compile and warm up
    full: list[float] = []
    typical: list[float] = []
    length = None
    n = frame.shape[0]
    for k in range(repeats):
        t0 = time.perf_counter()
        costmap.build(sensed, True)
        length = plan()
        full.append((time.perf_counter() - t0) * 1e3)
        centre = 35 + (k * (n - 70)) // max(1, repeats - 1)
        box = (centre - 35, centre + 35, centre - 35, centre + 35)
        t0 = time.perf_counter()
        costmap.build(sensed, box)
        plan()
        typical.append((time.perf_counter() - t0) * 1e3)
    return {
        "grid_cells": list(frame.shape),
        "repeats": repeats,
        "heuristic_weight": p.heuristic_weight,
        "replan_ms": _percentiles(typical),
        "full_replan_ms": _percentiles(full),
        "plan_length_m": None if length is None else round(length, 2),
    }
