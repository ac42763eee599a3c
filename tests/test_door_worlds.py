"""The built-in worlds with real-building doors, and the door-width sweep.

``maps/<name>_doors.json`` is the built-in world ``maps/<name>.json`` with its doors and gaps
narrowed from about 2 m to 0.9-1.0 m, as in real buildings (the P3-AT is 0.505 m wide,
0.626 m long). Everything else (bounds, other obstacles, starts, goals, scenarios, access
points) is the original's. A door's width here is its clear opening: the free gap between
the two obstacle bodies (a polyline's round end caps included), measured from the geometry.

These worlds are for measuring planners: the reactive navigator alone is not expected to
get through them, so no test here drives it. What is checked: each file is well formed and
loads; it differs from its original only in the door obstacles; each door measures its
stated width and nothing else narrows it; every route from a start to its goal passes at
least one such door (the original has a route wider than that); and the A* reference path
(``core.nav.astar.reference_path``, obstacles inflated by the robot's half width) exists for
every scenario, for the P3-AT and for the car.

``maps/doors/door_W.json`` is the door-width sweep: one wall with one door, the same layout
for every W, the wall ends at x = +-W/2 (so the clear opening is W minus the wall's 0.1 m
thickness).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest

from core.maps import load_map_json, validate_map
from core.maps.model import Map
from core.nav.astar import reference_path
from core.robots import RobotSpec, load_robot
from tests.test_builtin_maps import (
    BUILTIN,
    CLEARANCE_M,
    DOOR_SUFFIX,
    MAPS_DIR,
    Doc,
    _loader,
    _samples,
    all_map_names,
    check_loader_agrees,
    clearance,
    connected,
    gap_m,
    load_doc,
    obstacle_distance,
    scenarios,
    structure_problems,
    xy,
)

WIDTH_TOL_M = 0.002


@dataclass(frozen=True)
class Door:
    """A door between obstacles ``a`` and ``b``, centred on ``centre``, ``width_m`` clear."""

    a: str
    b: str
    centre: tuple[float, float]
    width_m: float


_MAZE_DOORS = (
    Door("inner_w", "inner_e", (0.0, -4.8), 0.9),  # inner ring, south opening
    Door("inner_w", "inner_e", (0.0, 4.8), 1.0),  # inner ring, north opening
    Door("baffle_s", "inner_e", (1.6, -5.375), 1.0),
    Door("baffle_e", "inner_e", (5.325, -1.6), 0.9),
    Door("baffle_n", "inner_w", (-1.6, 5.375), 1.0),
    Door("baffle_w", "inner_w", (-5.325, 1.6), 0.9),
)

DOORS: dict[str, tuple[Door, ...]] = {
    "rooms_doors": (
        Door("partition_x_s", "partition_x_mid", (0.0, -1.65), 0.9),  # SW-SE
        Door("partition_x_mid", "partition_x_n", (0.0, 1.65), 0.9),  # NW-NE
        Door("partition_y_w", "partition_y_mid", (-1.65, 0.0), 1.0),  # SW-NW
        Door("partition_y_mid", "partition_y_e", (1.65, 0.0), 1.0),  # SE-NE
    ),
    "autolab16_doors": (
        Door("corridor_s_w", "corridor_s_mid", (-2.2, -1.0), 1.0),  # SW office - corridor
        Door("corridor_s_mid", "corridor_s_e", (4.9, -1.0), 0.9),  # lab - corridor
        Door("office_sw_e_s", "office_sw_e_n", (-1.0, -5.7), 0.9),  # SW office - lab
        Door("corridor_n_w", "corridor_n_mid", (-4.75, 1.2), 1.0),  # corridor - NW office
        Door("corridor_n_mid", "corridor_n_e", (3.3, 1.2), 0.9),  # corridor - NE office
        Door("office_ne_w_s", "office_ne_w_n", (1.5, 6.2), 1.0),  # NW - NE office
    ),
    "narrow_passages_doors": (
        Door("row1_s", "row1_disc", (-4.5, -0.85), 0.9),
        Door("row1_disc", "row1_n", (-4.5, 0.9), 1.0),
        Door("row2_s", "row2_sm", (0.0, -2.675), 1.0),
        Door("row2_sm", "row2_nm", (0.0, 0.0), 0.9),
        Door("row2_nm", "row2_n", (0.0, 2.675), 1.0),
        Door("row3_s", "row3_diamond", (4.5, -0.95), 1.0),
        Door("row3_diamond", "row3_n", (4.5, 0.9), 0.9),
    ),
    "maze_middle_doors": _MAZE_DOORS,
    "maze_corner_doors": _MAZE_DOORS,
}
DOOR_WORLDS = sorted(DOORS)
ROBOTS = ("p3at", "car")


def original(name: str) -> str:
    return name.removesuffix(DOOR_SUFFIX)


def _obstacle(doc: Doc, oid: str) -> Doc:
    found: list[Doc] = [ob for ob in doc["obstacles"] if ob["id"] == oid]
    assert len(found) == 1, oid
    return found[0]


def local_gap_m(a: Doc, b: Doc, centre: tuple[float, float], radius_m: float = 1.5) -> float:
    """Free distance (m) between obstacles a and b, near ``centre`` (their parts within
    ``radius_m`` of it), so that two doors between the same pair are measured apart."""
    best = math.inf
    for one, other in ((a, b), (b, a)):
        pts, core_radius = _samples(one)
        near = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1]) <= radius_m
        if near.any():
            d = obstacle_distance(other, pts[near, 0], pts[near, 1])
            best = min(best, float(np.min(d)) - core_radius)
    return best


@cache
def _robot(name: str) -> RobotSpec:
    return load_robot(name)


@cache
def _map(name: str) -> Map:
    return load_map_json(MAPS_DIR / f"{name}.json")


# --- the door versions of the built-in worlds ------------------------------------------


def test_the_door_worlds_are_all_there_and_only_those() -> None:
    found = {n for n in all_map_names() if n.endswith(DOOR_SUFFIX)}
    assert found == set(DOOR_WORLDS)
    assert {original(n) for n in DOOR_WORLDS} <= set(BUILTIN)


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_door_world_follows_the_format_and_says_what_it_is(name: str) -> None:
    doc = load_doc(name)
    assert structure_problems(doc) == []
    assert doc["name"] == name, "a map's name is its file name"
    assert f"derived from maps/{original(name)}.json" in doc["source"]
    widths = {door.width_m for door in DOORS[name]}
    assert widths == {0.9, 1.0}, "door widths vary between 0.9 and 1.0 m"
    for w in widths:
        assert f"{w} m" in doc["description"], f"the description gives the {w} m doors"
    m = _map(name)
    assert validate_map(m) == []
    assert m.scenario_pairs(), "every door world has its scenarios"


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_the_loader_reads_each_door_world_as_written(name: str) -> None:
    load = _loader()
    assert load is not None
    check_loader_agrees(name, load)


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_door_world_is_its_original_but_for_the_doors(name: str) -> None:
    doc, orig = load_doc(name), load_doc(original(name))
    keep = set(orig) - {"name", "description", "source", "obstacles"}
    assert set(doc) == set(orig)
    assert {k: doc[k] for k in keep} == {k: orig[k] for k in keep}
    door_ids = {oid for door in DOORS[name] for oid in (door.a, door.b)}
    assert [ob["id"] for ob in doc["obstacles"]] == [ob["id"] for ob in orig["obstacles"]]
    for ob, ob0 in zip(doc["obstacles"], orig["obstacles"], strict=True):
        if ob["id"] in door_ids:
            assert ob["type"] == ob0["type"] and set(ob) == set(ob0), ob["id"]
            assert ob.get("thickness_m") == ob0.get("thickness_m"), ob["id"]
        else:
            assert ob == ob0, f"{ob['id']} is not part of a door and must not change"
    changed = {ob["id"] for ob, ob0 in zip(doc["obstacles"], orig["obstacles"], strict=True)}
    changed = {oid for oid in changed if _obstacle(doc, oid) != _obstacle(orig, oid)}
    assert changed, "a door world narrows some doors"
    assert changed <= door_ids


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_doors_measure_their_stated_width(name: str) -> None:
    doc = load_doc(name)
    for door in DOORS[name]:
        a, b = _obstacle(doc, door.a), _obstacle(doc, door.b)
        gap = local_gap_m(a, b, door.centre)
        assert gap == pytest.approx(door.width_m, abs=WIDTH_TOL_M), door
        # Nothing else narrows it: the door's centre is half its width from everything.
        room = float(clearance(doc, np.asarray(door.centre[0]), np.asarray(door.centre[1])))
        assert room == pytest.approx(0.5 * door.width_m, abs=WIDTH_TOL_M), door


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_every_route_passes_a_real_door(name: str) -> None:
    # A disc a little wider than the widest door cannot get from start to goal, although it
    # can in the original world: every route goes through at least one of the new doors.
    radius_m = 0.5 * max(door.width_m for door in DOORS[name]) + 0.025
    for start, goal in scenarios(load_doc(name)):
        a, b = xy(start), xy(goal)
        assert connected(original(name), radius_m, a, b, diagonal=False), (start, goal)
        assert not connected(name, radius_m, a, b, diagonal=True), (
            f"{start['name']} -> {goal['name']} has a route wider than the doors"
        )


@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_door_world_starts_and_goals_are_inside_and_clear(name: str) -> None:
    doc = load_doc(name)
    for p in doc["starts"] + doc["goals"]:
        room = float(clearance(doc, np.asarray(p["x"]), np.asarray(p["y"])))
        assert room >= CLEARANCE_M, f"{p['name']} is only {room:.2f} m from an obstacle"


@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("name", DOOR_WORLDS)
def test_a_reference_path_exists_for_every_scenario(name: str, robot_name: str) -> None:
    m, robot = _map(name), _robot(robot_name)
    assert robot.half_width_m < 0.5 * min(door.width_m for door in DOORS[name])
    for start, goal in m.scenario_pairs():
        a, b = (start.x_m, start.y_m), (goal.x_m, goal.y_m)
        path = reference_path(m, robot, a, b)
        assert path is not None, f"{robot_name}: no path {start.name} -> {goal.name}"
        assert math.dist(a, b) - 0.1 <= path.length_m < 3.0 * math.dist(a, b)


# --- the door-width sweep --------------------------------------------------------------

SWEEP_DIR = MAPS_DIR / "doors"
SWEEP_BASE = "door_1.3"


def sweep_names() -> list[str]:
    return sorted(p.stem for p in SWEEP_DIR.glob("door_*.json"))


def _sweep_width(name: str) -> float:
    return float(name.removeprefix("door_"))


def test_the_sweep_runs_from_0_8_to_2_1_m() -> None:
    widths = {_sweep_width(n) for n in sweep_names()}
    assert {0.8, 0.9, 1.0, 1.1, 1.3, 1.5, 1.7, 1.9, 2.1} <= widths


@pytest.mark.parametrize("name", sweep_names())
def test_sweep_maps_share_one_layout_but_for_the_door(name: str) -> None:
    doc = json.loads((SWEEP_DIR / f"{name}.json").read_text())
    base = json.loads((SWEEP_DIR / f"{SWEEP_BASE}.json").read_text())
    w = _sweep_width(name)
    assert structure_problems(doc) == []
    assert doc["name"] == name
    assert doc["description"] == base["description"].replace("1.3 m door", f"{w} m door")
    keep = set(base) - {"name", "description", "obstacles"}
    assert {k: doc[k] for k in keep} == {k: base[k] for k in keep}
    wall_w, wall_e = doc["obstacles"]
    assert wall_w["points"] == [[-7, 0], [-0.5 * w, 0]]
    assert wall_e["points"] == [[0.5 * w, 0], [7, 0]]
    for ob, ob0 in zip(doc["obstacles"], base["obstacles"], strict=True):
        assert {k: v for k, v in ob.items() if k != "points"} == {
            k: v for k, v in ob0.items() if k != "points"
        }
    # W is measured between the wall ends' centre lines; the clear opening is W - 0.1.
    assert gap_m(wall_w, wall_e) == pytest.approx(w - wall_w["thickness_m"], abs=WIDTH_TOL_M)
    m = load_map_json(SWEEP_DIR / f"{name}.json")
    assert validate_map(m) == []
    for robot_name in ROBOTS:
        for start, goal in m.scenario_pairs():
            path = reference_path(
                m, _robot(robot_name), (start.x_m, start.y_m), (goal.x_m, goal.y_m)
            )
            assert path is not None, (robot_name, start.name, goal.name)
