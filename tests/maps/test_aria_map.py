"""ARIA 2D-Map text files: a tiny map written here exercises every part of the format."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from core.maps import (
    AriaImportOptions,
    MapFormatError,
    import_aria_map,
    load_map,
    parse_aria_map,
    validate_map,
)

TINY = """2D-Map
MinPos: -1000 -2000
MaxPos: 3000 4000
NumPoints: 7
LineMinPos: -1500 -2000
LineMaxPos: 3000 4100
NumLines: 2
Resolution: 100
MapInfo: GoalType Name=Waypoint "Label=Waypoint"
Cairn: Goal 500 500 0 "" ICON "kitchen"
Cairn: Goal 600 500 0 "" ICON "kitchen"
Cairn: GoalWithHeading 700 500 90 "" ICON ""
Cairn: Waypoint 800 800 0 "" ICON "w 1"
Cairn: RobotHome 0 0 90 "" ICON "home"
Cairn: Dock 100 -1000 -45 "" ICON "Dock"
Cairn: ForbiddenLine 0 0 0 "" ICON "" -1500 -2000 -1500 4100
Cairn: Sim.BoxObstacle 2000 2000 90 "" ICON "" 1900 1800 2100 2200
Cairn: ForbiddenArea 0 0 0 "" ICON "" 0 0 10 10
LINES
-1000 -2000 3000 -2000
0 0 0 0
DATA
1000 3000
1100 3000
1200 3000
1000 3100
1100 3100
1200 3100
2500 -1500
"""


def _box(points: tuple[tuple[float, float], ...]) -> tuple[float, float, float, float]:
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return (min(xs), min(ys), max(xs), max(ys))


def test_tiny_map_imports_every_part(tmp_path: Path) -> None:
    path = tmp_path / "tiny.map"
    path.write_text(TINY)
    m = load_map(path)
    assert m.name == "tiny" and not m.boundary_walls
    # Bounds: the union of MinPos/MaxPos and LineMinPos/LineMaxPos, mm -> m.
    assert (m.bounds.xmin_m, m.bounds.ymin_m, m.bounds.xmax_m, m.bounds.ymax_m) == (
        -1.5,
        -2.0,
        3.0,
        4.1,
    )
    # Goals keep their names; repeats get a suffix, empty names the cairn type; declared
    # goal types count too.
    assert [(g.name, g.x_m, g.y_m) for g in m.goals] == [
        ("kitchen", 0.5, 0.5),
        ("kitchen_2", 0.6, 0.5),
        ("GoalWithHeading", 0.7, 0.5),
        ("w 1", 0.8, 0.8),
    ]
    assert [(s.name, s.x_m, s.y_m) for s in m.starts] == [("home", 0.0, 0.0), ("Dock", 0.1, -1.0)]
    assert m.starts[0].heading_rad == pytest.approx(math.pi / 2)
    assert m.starts[1].heading_rad == pytest.approx(-math.pi / 4)

    walls = [o for o in m.obstacles if o.kind == "polyline"]
    assert [w.points for w in walls] == [((-1.0, -2.0), (3.0, -2.0)), ((-1.5, -2.0), (-1.5, 4.1))]
    assert all(w.thickness_m == 0.05 for w in walls)
    assert m.extras["zero_length_lines_skipped"] == 1

    polygons = [o for o in m.obstacles if o.kind == "polygon"]
    boxes = sorted(_box(o.points) for o in polygons)
    # DATA points are cell centres on the 100 mm lattice: a 3 x 2 block and a single cell.
    assert boxes[0] == pytest.approx((0.95, 2.95, 1.25, 3.15))
    # The simulator box, turned 90 degrees about its cairn position (2, 2).
    assert boxes[1] == pytest.approx((1.8, 1.9, 2.2, 2.1))
    assert boxes[2] == pytest.approx((2.45, -1.55, 2.55, -1.45))
    assert m.extras["point_rectangles"] == 2
    assert m.extras["ignored_cairns"] == {"ForbiddenArea": 1}
    assert validate_map(m) == []


def test_lattice_defaults_to_20_mm_and_thickness_is_an_option() -> None:
    text = "2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\nLINES\n0 0 1000 0\nDATA\n100 100\n120 100\n"
    options = AriaImportOptions(wall_thickness_m=0.2)
    m = parse_aria_map(text, name="t", options=options)
    wall, cells = m.obstacles
    assert wall.thickness_m == 0.2
    assert _box(cells.points) == pytest.approx((0.09, 0.09, 0.13, 0.11))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("P2\n3 3\n", "line 1: expected the '2D-Map' signature"),
        ("2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nLINES\n0 0 one 1\n", "line 5: expected 4 numbers"),
        ("2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nDATA\n0\n", "line 5: expected 2 numbers, got '0'"),
        ("2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nCairn: Goal 0 0 0\n", "line 4: expected Cairn: Type"),
        ('2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nCairn: Goal 0 0 0 "x ICON\n', "No closing quotation"),
        ("2D-Map\nNumPoints: 0\n", "MinPos and MaxPos are missing"),
        ("2D-Map\nMinPos: 0 0\nMaxPos: 1 1\njunk here\n", "line 4: expected 'Key: value'"),
    ],
)
def test_malformed_files_say_where(text: str, message: str) -> None:
    with pytest.raises(MapFormatError, match=message):
        parse_aria_map(text, name="bad", source="bad.map")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="map file not found"):
        import_aria_map(tmp_path / "absent.map")
