"""The real maps in data/worlds (Stage bitmaps and an ARIA map)."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from core.datasets import data_dir
from core.maps import Map, import_aria_map, import_stage_bitmap, load_real_scenarios, validate_map

DATA_DIR = data_dir()
WORLDS = DATA_DIR / "worlds"


def _entries() -> list[dict[str, Any]]:
    entries: list[dict[str, Any]] = json.loads((WORLDS / "scenarios.json").read_text())["scenarios"]
    return entries


def _bitmaps() -> dict[str, tuple[float, float]]:
    if not (WORLDS / "scenarios.json").is_file():
        return {}
    return {
        e["map_file"]: (float(e["size_m"][0]), float(e["size_m"][1]))
        for e in _entries()
        if e["map_file"].endswith(".png")
    }


def _in_rectangle(x: float, y: float, points: tuple[tuple[float, float], ...]) -> bool:
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return min(xs) <= x <= max(xs) and min(ys) <= y <= max(ys)


@pytest.mark.parametrize("map_file", sorted(_bitmaps()) or ["(none)"])
def test_stage_bitmap_bounds_and_free_scenario_points(map_file: str) -> None:
    size = _bitmaps()[map_file]
    m = import_stage_bitmap(WORLDS / map_file, size_m=size)
    sx, sy = size
    assert (m.bounds.xmin_m, m.bounds.ymin_m) == (-sx / 2, -sy / 2)
    assert (m.bounds.xmax_m, m.bounds.ymax_m) == (sx / 2, sy / 2)
    assert all(o.kind == "polygon" and len(o.points) == 4 for o in m.obstacles)
    entries = [e for e in _entries() if e["map_file"] == map_file]
    assert entries and m.extras["dark_bbox_px"] == entries[0]["dark_bbox_px"]
    for e in entries:
        for key in ("start_xy_m", "goal_xy_m"):
            x, y = e[key]
            assert m.bounds.contains(x, y)
            hits = [k for k, o in enumerate(m.obstacles) if _in_rectangle(x, y, o.points)]
            assert hits == [], f"{e['id']} {key} ({x}, {y}) is inside obstacles {hits}"
    assert validate_map(m) == []


def test_the_809_by_689_autolab_bitmap_imports() -> None:
    # How fast is a benchmark (nfnav bench --profile: micro.bitmap_import_s), not a timed test.
    m = import_stage_bitmap(WORLDS / "autolab.png", size_m=(20.0, 20.0))
    assert m.extras["image_px"] == (809, 689)
    assert m.obstacles and validate_map(m) == []


def test_amr_office_has_its_goals_and_header_bounds() -> None:
    m = import_aria_map(WORLDS / "AMROffice.map")
    # Header: MinPos -11676 -4389, MaxPos 5164 26511, LineMinPos -11682 -4183,
    # LineMaxPos 5213 26519 (mm): the bounds enclose both boxes.
    assert (m.bounds.xmin_m, m.bounds.ymin_m) == (-11.682, -4.389)
    assert (m.bounds.xmax_m, m.bounds.ymax_m) == (5.213, 26.519)
    assert [g.name for g in m.goals] == ["Outside", "room4", "Far Away", "room2", "room1"]
    assert m.goal("room4").x_m == 2.471 and m.goal("room4").y_m == -2.473
    assert [s.name for s in m.starts] == ["Dock"]
    assert m.extras["lines"] == 243 and m.extras["points"] == 23181
    ids = [o.id for o in m.obstacles]
    assert sum(i.startswith("forbidden_line_") for i in ids) == 7
    assert sum(i.startswith("box_") for i in ids) == 5
    assert validate_map(m) == []


def test_load_real_scenarios_shares_maps_and_aims_starts_at_goals() -> None:
    scenarios = load_real_scenarios(DATA_DIR)
    assert [e["id"] for *_, e in scenarios] == [e["id"] for e in _entries()]
    by_file: dict[str, set[int]] = {}
    for m, start, goal, entry in scenarios:
        assert isinstance(m, Map)
        assert (start.x_m, start.y_m) == tuple(entry["start_xy_m"])
        assert (goal.x_m, goal.y_m) == tuple(entry["goal_xy_m"])
        assert m.scenario_pairs() == [(start, goal)]
        # No heading in the file: the start faces the goal.
        dx, dy = goal.x_m - start.x_m, goal.y_m - start.y_m
        assert abs(dx * math.sin(start.heading_rad) - dy * math.cos(start.heading_rad)) < 1e-9
        assert dx * math.cos(start.heading_rad) + dy * math.sin(start.heading_rad) > 0
        assert validate_map(m) == []  # start and goal in free space, inside the bounds
        by_file.setdefault(entry["map_file"], set()).add(id(m.obstacles))
    # One import per map file: its scenarios share the very same obstacle tuple.
    assert all(len(ids) == 1 for ids in by_file.values())
