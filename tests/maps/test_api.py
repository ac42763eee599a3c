"""The public surface of ``core.maps`` and its exception tree."""

from __future__ import annotations

import core.maps
from core.maps import MapFileNotFoundError, MapFormatError


def test_public_names_are_pinned() -> None:
    assert sorted(core.maps.__all__) == sorted(
        [
            "DEFAULT_MAX_PIXELS",
            "SUPPORTED_SUFFIXES",
            "AccessPoint",
            "AriaImportOptions",
            "Bounds",
            "Goal",
            "Map",
            "MapFileNotFoundError",
            "MapFormatError",
            "Obstacle",
            "Point",
            "Scenario",
            "StartPose",
            "dumps_map",
            "first_obstacle_containing",
            "import_aria_map",
            "import_ros_map",
            "import_stage_bitmap",
            "load_map",
            "load_map_json",
            "load_real_scenarios",
            "map_from_dict",
            "map_to_dict",
            "merge_rectangles",
            "parse_aria_map",
            "point_in_obstacle",
            "rectangle",
            "save_map_json",
            "stage_map_from_dark",
            "validate_map",
        ]
    )
    assert all(hasattr(core.maps, name) for name in core.maps.__all__)


def test_errors_carry_their_problems_and_source() -> None:
    one = MapFormatError("bounds.xmax: required field is missing; add it", source="a.json")
    assert isinstance(one, ValueError)
    assert str(one) == "a.json: bounds.xmax: required field is missing; add it"
    many = MapFormatError(["first", "second"])
    assert many.problems == ("first", "second") and many.source == ""
    assert str(many) == "2 problems:\n  - first\n  - second"
    missing = MapFileNotFoundError("maps/x.json")
    assert isinstance(missing, MapFormatError) and isinstance(missing, FileNotFoundError)
    assert "maps/x.json" in str(missing) and missing.problems == (str(missing),)
