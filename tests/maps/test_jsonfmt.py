"""The nfnav JSON map format: conversion both ways and every validation message."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.maps import (
    Bounds,
    Map,
    MapFileNotFoundError,
    MapFormatError,
    Obstacle,
    StartPose,
    dumps_map,
    load_map_json,
    map_from_dict,
    map_to_dict,
    save_map_json,
)

Doc = dict[str, Any]


def example_doc() -> Doc:
    """One of everything, as in docs/map-format.md."""
    return {
        "format": "nfnav-map",
        "version": 1,
        "name": "sampler",
        "description": "one obstacle of each kind",
        "source": "test",
        "robot": "p3at",
        "bounds": {"xmin": -8, "ymin": -8, "xmax": 8, "ymax": 8},
        "boundary_walls": True,
        "obstacles": [
            {"type": "polygon", "points": [[0, 0], [1, 0], [1, 1], [0, 1]], "id": "box1"},
            {"type": "rectangle", "min": [2, 2], "max": [3, 4]},
            {"type": "polyline", "points": [[-6, 0], [-1, 0]], "thickness_m": 0.1},
            {"type": "circle", "center": [1, -3], "radius_m": 0.3},
        ],
        "starts": [{"name": "A", "x": -5, "y": -5, "heading_deg": 45}],
        "goals": [{"name": "G", "x": 5, "y": 5}, {"name": "H", "x": 5, "y": -5}],
        "scenarios": [{"start": "A", "goal": "G"}],
        "access_points": [
            {"name": "ap1", "x": -15, "y": -15, "p0_dbm": -25, "gamma": 2, "sigma_db": 3}
        ],
    }


def test_reads_every_field_into_the_model() -> None:
    m = map_from_dict(example_doc())
    assert m.name == "sampler" and m.robot == "p3at" and m.boundary_walls
    assert m.bounds == Bounds(-8.0, -8.0, 8.0, 8.0)
    box, rect, wall, disc = m.obstacles
    assert box == Obstacle("polygon", ((0, 0), (1, 0), (1, 1), (0, 1)), id="box1")
    # The rectangle sugar becomes a counter-clockwise polygon from its lower-left corner.
    assert rect.kind == "polygon" and rect.points == ((2, 2), (3, 2), (3, 4), (2, 4))
    assert wall.kind == "polyline" and wall.thickness_m == 0.1
    assert disc.kind == "circle" and disc.points == ((1, -3),) and disc.radius_m == 0.3
    assert m.starts == (StartPose("A", -5.0, -5.0, math.pi / 4),)
    assert [g.name for g in m.goals] == ["G", "H"]
    assert m.scenario_pairs() == [(m.start("A"), m.goal("G"))]
    ap = m.access_points[0]
    assert (ap.x_m, ap.y_m, ap.p0_dbm, ap.gamma, ap.sigma_db) == (-15, -15, -25, 2, 3)


def test_defaults_of_optional_fields() -> None:
    doc = {
        "format": "nfnav-map",
        "version": 1,
        "name": "bare",
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
        "obstacles": [{"type": "polyline", "points": [[1, 1], [2, 2]]}],
        "starts": [{"name": "S", "x": 0.5, "y": 0.5}],
        "goals": [{"name": "G1", "x": 3, "y": 2}, {"name": "G2", "x": 3, "y": 1}],
        "access_points": [{"name": "ap", "x": 0, "y": 0}],
    }
    m = map_from_dict(doc)
    assert (m.robot, m.boundary_walls, m.description, m.source) == ("p3at", True, "", "")
    assert m.obstacles[0].thickness_m == 0.1
    assert m.starts[0].heading_rad == 0.0
    ap = m.access_points[0]
    assert (ap.p0_dbm, ap.gamma, ap.sigma_db) == (-25.0, 2.0, 3.0)
    # No scenarios listed: every start with every goal.
    assert [(s.name, g.name) for s, g in m.scenario_pairs()] == [("S", "G1"), ("S", "G2")]


def test_dict_round_trip_is_exact() -> None:
    m = map_from_dict(example_doc())
    d = map_to_dict(m)
    assert map_from_dict(d) == m
    assert d["obstacles"][1] == {"type": "polygon", "points": [[2, 2], [3, 2], [3, 4], [2, 4]]}
    assert d["starts"][0]["heading_deg"] == 45
    # What the writer produces is itself a fixed point.
    assert map_to_dict(map_from_dict(d)) == d


@given(st.floats(min_value=-720, max_value=720, allow_nan=False))
def test_headings_read_from_degrees_survive_bit_for_bit(heading_deg: float) -> None:
    m = map_from_dict(
        {**example_doc(), "starts": [{"name": "A", "x": 0, "y": -5, "heading_deg": heading_deg}]}
    )
    assert map_from_dict(map_to_dict(m)) == m


@given(st.floats(min_value=-4 * math.pi, max_value=4 * math.pi, allow_nan=False))
def test_any_heading_in_radians_comes_back_within_one_ulp(heading_rad: float) -> None:
    m = Map("h", Bounds(-1, -1, 1, 1), starts=(StartPose("S", 0.0, 0.0, heading_rad),))
    back = map_from_dict(map_to_dict(m)).starts[0].heading_rad
    assert abs(back - heading_rad) <= math.ulp(heading_rad)


def test_file_round_trip_and_layout(tmp_path: Path) -> None:
    m = map_from_dict(example_doc())
    path = tmp_path / "sampler.json"
    save_map_json(m, path)
    assert load_map_json(path) == m
    text = path.read_text()
    assert json.loads(text) == map_to_dict(m)
    # One obstacle per line keeps big imported maps readable and diffable.
    assert text == dumps_map(m)
    assert text.count("\n") == len(text.splitlines()) and '    {"type": "circle"' in text


def test_saving_an_invalid_map_is_refused(tmp_path: Path) -> None:
    m = Map("bad", Bounds(0, 0, 1, 1), starts=(StartPose("S", 5.0, 0.5),))
    with pytest.raises(MapFormatError, match=r"starts\[0\]\.x: 5\.0 is outside bounds \[0, 1\]"):
        save_map_json(m, tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(MapFileNotFoundError, match="map file not found") as missing:
        load_map_json(tmp_path / "nope.json")
    assert isinstance(missing.value, FileNotFoundError)
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "nfnav-map",\n "version": 1,,}')
    with pytest.raises(MapFormatError, match=r"broken\.json: line 2 column 15: not valid JSON"):
        load_map_json(broken)
    bad = tmp_path / "bad.json"
    doc = example_doc()
    doc["obstacles"][3]["radius_m"] = -0.3
    bad.write_text(json.dumps(doc))
    with pytest.raises(MapFormatError, match=r"bad\.json: obstacles\[3\]\.radius_m: must be > 0"):
        load_map_json(bad)


def _set(path: str, value: Any) -> Callable[[Doc], None]:
    """An edit of the example document: set the value at a dotted path (ints index lists)."""

    def edit(doc: Doc) -> None:
        *parents, last = (int(p) if p.isdigit() else p for p in path.split("."))
        target: Any = doc
        for p in parents:
            target = target[p]
        target[last] = value

    return edit


def _delete(path: str) -> Callable[[Doc], None]:
    def edit(doc: Doc) -> None:
        *parents, last = (int(p) if p.isdigit() else p for p in path.split("."))
        target: Any = doc
        for p in parents:
            target = target[p]
        del target[last]

    return edit


def _edits(*edits: Callable[[Doc], None]) -> Callable[[Doc], None]:
    def edit(doc: Doc) -> None:
        for e in edits:
            e(doc)

    return edit


def _append(field: str, item: Any) -> Callable[[Doc], None]:
    def edit(doc: Doc) -> None:
        doc[field].append(item)

    return edit


INVALID: list[tuple[str, Callable[[Doc], None], str]] = [
    (
        "negative radius",
        _set("obstacles.3.radius_m", -0.3),
        "obstacles[3].radius_m: must be > 0, got -0.3",
    ),
    (
        "zero thickness",
        _set("obstacles.2.thickness_m", 0),
        "obstacles[2].thickness_m: must be > 0, got 0",
    ),
    (
        "start outside the bounds",
        _set("starts.0.x", 12.0),
        "starts[0].x: 12.0 is outside bounds [-8, 8]",
    ),
    (
        "goal outside the bounds",
        _set("goals.1.y", -9),
        "goals[1].y: -9.0 is outside bounds [-8, 8]",
    ),
    (
        "unknown goal in a scenario",
        _append("scenarios", {"start": "A", "goal": "Z"}),
        "scenarios[1].goal: unknown goal 'Z' (goals: G, H)",
    ),
    (
        "unknown start in a scenario",
        _set("scenarios.0.start", "B"),
        "scenarios[0].start: unknown start 'B' (starts: A)",
    ),
    (
        "polygon with two points",
        _set("obstacles.0.points", [[0, 0], [1, 0]]),
        "obstacles[0].points: a polygon needs at least 3 points, got 2",
    ),
    (
        "self-intersecting polygon",
        _set("obstacles.0.points", [[0, 0], [1, 1], [1, 0], [0, 1]]),
        "obstacles[0].points: polygon is self-intersecting (edge 0 meets edge 2)",
    ),
    (
        "polygon that folds back on itself",
        _set("obstacles.0.points", [[0, 0], [2, 0], [1, 0], [1, 1]]),
        "obstacles[0].points: polygon is self-intersecting",
    ),
    (
        "polygon closed by repeating the first point",
        _set("obstacles.0.points", [[0, 0], [1, 0], [1, 1], [0, 0]]),
        "obstacles[0].points[3]: repeats points[0] [0, 0]; polygons close themselves",
    ),
    (
        "collinear polygon",
        _set("obstacles.0.points", [[0, 0], [1, 0], [2, 0]]),
        "obstacles[0].points: polygon is self-intersecting",
    ),
    (
        "polyline with one point",
        _set("obstacles.2.points", [[0, 0]]),
        "obstacles[2].points: a polyline needs at least 2 points, got 1",
    ),
    (
        "polyline with a zero-length segment",
        _set("obstacles.2.points", [[-6, 0], [-6, 0], [-1, 0]]),
        "obstacles[2].points[1]: repeats the previous point [-6, 0]",
    ),
    (
        "rectangle upside down",
        _set("obstacles.1.max", [1, 4]),
        "obstacles[1]: rectangle max [1, 4] must exceed min [2, 2] in both x and y",
    ),
    (
        "duplicate start name",
        _append("starts", {"name": "A", "x": 0, "y": -6}),
        "starts[1].name: duplicate name 'A' (also starts[0]); names must be unique",
    ),
    (
        "duplicate goal name",
        _set("goals.1.name", "G"),
        "goals[1].name: duplicate name 'G' (also goals[0])",
    ),
    (
        "duplicate obstacle id",
        _set("obstacles.3.id", "box1"),
        "obstacles[3].id: duplicate id 'box1' (also obstacles[0])",
    ),
    ("unknown top-level key", _set("colour", "red"), "colour: unknown field (allowed: format,"),
    (
        "unknown key in a start",
        _set("starts.0.theta", 1),
        "starts[0].theta: unknown field (allowed: name, x, y, heading_deg)",
    ),
    (
        "unknown key in an obstacle",
        _set("obstacles.3.radius", 1),
        "obstacles[3].radius: unknown field (allowed: type, center, radius_m, id)",
    ),
    (
        "unknown obstacle type",
        _set("obstacles.1.type", "triangle"),
        "obstacles[1].type: unknown obstacle type 'triangle' (types: polygon, rectangle,",
    ),
    ("missing obstacle type", _delete("obstacles.0.type"), "obstacles[0].type: required field"),
    ("missing required field", _delete("bounds.xmax"), "bounds.xmax: required field is missing"),
    ("missing name", _delete("name"), "name: required field is missing; add it"),
    ("text for a number", _set("goals.0.x", "5"), "goals[0].x: must be a finite number, got '5'"),
    ("NaN", _set("goals.0.x", math.nan), "goals[0].x: must be a finite number, got nan"),
    (
        "three-number point",
        _set("obstacles.3.center", [1, 2, 3]),
        "obstacles[3].center: must be a point [x, y] (two numbers), got [1, 2, 3]",
    ),
    ("wrong format tag", _set("format", "geojson"), "format: must be 'nfnav-map', got 'geojson'"),
    ("future version", _set("version", 2), "version: this nfnav reads version 1 maps, got 2"),
    ("empty bounds", _set("bounds.xmax", -8), "bounds: xmax (-8) must be greater than xmin (-8)"),
    ("unknown robot", _set("robot", "r2d2"), "robot: unknown robot 'r2d2' (robots: car, p3at)"),
    (
        "start inside an obstacle",
        _edits(_set("starts.0.x", 0.5), _set("starts.0.y", 0.25)),
        "starts[0]: (0.5, 0.25) lies inside obstacles[0] (id 'box1'); move it into free space",
    ),
    (
        "goal inside a circle",
        _edits(_set("goals.1.x", 1.1), _set("goals.1.y", -3.1)),
        "goals[1]: (1.1, -3.1) lies inside obstacles[3]; move it",
    ),
    (
        "negative sigma",
        _set("access_points.0.sigma_db", -1),
        "access_points[0].sigma_db: must be >= 0",
    ),
    ("non-boolean walls", _set("boundary_walls", "yes"), "boundary_walls: must be true or false"),
]


@pytest.mark.parametrize(("edit", "message"), [c[1:] for c in INVALID], ids=[c[0] for c in INVALID])
def test_each_rule_has_a_precise_message(edit: Callable[[Doc], None], message: str) -> None:
    doc = copy.deepcopy(example_doc())
    edit(doc)
    with pytest.raises(MapFormatError) as info:
        map_from_dict(doc)
    assert any(message in p for p in info.value.problems), info.value.problems
    assert message in str(info.value)


def test_all_problems_are_reported_at_once() -> None:
    doc = example_doc()
    doc["starts"][0]["x"] = 12.0
    doc["goals"][1]["name"] = "G"
    doc["obstacles"][0]["points"] = [[0, 0], [1, 0]]
    with pytest.raises(MapFormatError) as info:
        map_from_dict(doc, source="three.json")
    assert len(info.value.problems) == 3
    assert str(info.value).startswith("three.json: 3 problems:\n  - ")


def test_a_document_must_be_an_object() -> None:
    with pytest.raises(MapFormatError, match=r"must be a JSON object \{\.\.\.\}, got list"):
        map_from_dict([1, 2])  # type: ignore[arg-type]


def test_the_documented_example_is_a_valid_map() -> None:
    doc_path = Path(__file__).resolve().parents[2] / "docs" / "map-format.md"
    text = doc_path.read_text()
    example = text.split("```json\n", 1)[1].split("```", 1)[0]
    m = map_from_dict(json.loads(example))
    assert m.name == "corridor" and len(m.obstacles) == 4
    assert [(s.name, g.name) for s, g in m.scenario_pairs()] == [("west", "east")]
