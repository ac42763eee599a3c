"""Maps: the model, the nfnav JSON format and importers of other formats."""

from core.maps.aria_map import AriaImportOptions, import_aria_map, parse_aria_map
from core.maps.errors import MapFileNotFoundError, MapFormatError
from core.maps.geometry import first_obstacle_containing, point_in_obstacle
from core.maps.imageio import DEFAULT_MAX_PIXELS
from core.maps.jsonfmt import dumps_map, map_from_dict, map_to_dict
from core.maps.loader import SUPPORTED_SUFFIXES, load_map, load_map_json, save_map_json
from core.maps.model import (
    AccessPoint,
    Bounds,
    Goal,
    Map,
    Obstacle,
    Point,
    Scenario,
    StartPose,
    rectangle,
)
from core.maps.raster import merge_rectangles
from core.maps.ros_map import import_ros_map
from core.maps.scenarios import load_real_scenarios
from core.maps.stage_bitmap import import_stage_bitmap, stage_map_from_dark
from core.maps.validate import validate_map

__all__ = [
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
