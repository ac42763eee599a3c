"""Maps: the model, the nfnav JSON format and importers of other formats."""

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

__all__ = [
    "AccessPoint",
    "Bounds",
    "Goal",
    "Map",
    "Obstacle",
    "Point",
    "Scenario",
    "StartPose",
    "rectangle",
]
