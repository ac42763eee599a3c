"""The real-world test scenarios: maps imported from ``worlds/`` with their start and goal.

``data_dir`` is a data folder holding ``worlds/scenarios.json`` (the shipped one:
:func:`core.datasets.data_dir`) (see that folder's
README). Each scenario entry names a ``map_file`` in ``worlds/`` and gives ``start_xy_m`` and
``goal_xy_m`` in that map's world frame (metres). Bitmaps are imported at the entry's
``size_m``; ARIA ``.map`` files carry their own scale, so ``size_m`` is ignored for them and may
be absent. A start heading comes from ``start_heading_deg`` when the entry has one, else it
points at the goal.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from core.maps.errors import MapFileNotFoundError, MapFormatError
from core.maps.loader import load_map
from core.maps.model import Goal, Map, Scenario, StartPose

__all__ = ["load_real_scenarios"]

_BITMAP_SUFFIXES = (".png", ".pgm")


def _pair(entry: dict[str, Any], key: str, where: str, src: str) -> tuple[float, float]:
    value = entry.get(key)
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise MapFormatError(f"{where}.{key}: must be [x, y], got {value!r}", source=src)
    return (float(value[0]), float(value[1]))


def load_real_scenarios(data_dir: str | Path) -> list[tuple[Map, StartPose, Goal, dict[str, Any]]]:
    """Per scenario of ``worlds/scenarios.json``: ``(map, start, goal, entry)``.

    Each map file is imported once and shared by its scenarios; the map returned carries the
    scenario's start (named ``"start"``) and goal (``"goal"``) and that one pair as its only
    scenario, so ``map.scenario_pairs()`` runs exactly it. ``entry`` is the scenario's dict as
    read (ids, clearances, shortest path lengths, ...).
    """
    worlds = Path(data_dir) / "worlds"
    index = worlds / "scenarios.json"
    if not index.is_file():
        raise MapFileNotFoundError(str(index))
    try:
        document = json.loads(index.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise MapFormatError(f"not valid JSON ({exc})", source=str(index)) from None
    entries = document.get("scenarios") if isinstance(document, dict) else None
    if not isinstance(entries, list):
        raise MapFormatError("scenarios: must be a list of scenario objects", source=str(index))

    cache: dict[tuple[str, tuple[float, float] | None], Map] = {}
    out: list[tuple[Map, StartPose, Goal, dict[str, Any]]] = []
    for i, entry in enumerate(entries):
        where = f"scenarios[{i}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("map_file"), str):
            raise MapFormatError(
                f"{where}.map_file: must name a file in worlds/", source=str(index)
            )
        map_file: str = entry["map_file"]
        size: tuple[float, float] | None = None
        if Path(map_file).suffix.lower() in _BITMAP_SUFFIXES:
            size = _pair(entry, "size_m", where, str(index))
        key = (map_file, size)
        if key not in cache:
            cache[key] = load_map(worlds / map_file, size_m=size)
        base = cache[key]
        sx, sy = _pair(entry, "start_xy_m", where, str(index))
        gx, gy = _pair(entry, "goal_xy_m", where, str(index))
        heading_deg = entry.get("start_heading_deg")
        if isinstance(heading_deg, int | float) and not isinstance(heading_deg, bool):
            heading_rad = math.radians(heading_deg)
        else:
            heading_rad = math.atan2(gy - sy, gx - sx)
        start = StartPose("start", sx, sy, heading_rad)
        goal = Goal("goal", gx, gy)
        scenario_map = replace(
            base.with_start(start).with_goal(goal), scenarios=(Scenario("start", "goal"),)
        )
        out.append((scenario_map, start, goal, entry))
    return out
