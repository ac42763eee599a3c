"""The nfnav JSON map format, version 1: dict <-> :class:`~core.maps.model.Map`.

``map_from_dict`` checks the document's shape (pydantic, :mod:`core.maps.schema`), converts
it (``rectangle`` becomes a 4-vertex counter-clockwise polygon, ``heading_deg`` becomes
radians) and then checks the cross-field rules (:mod:`core.maps.validate`); every problem
found is reported together in one :class:`~core.maps.errors.MapFormatError`.

``map_to_dict`` writes what the model holds (so rectangles come back as polygons) and is an
exact inverse: ``map_from_dict(map_to_dict(m)) == m`` for any map the reader produced. For
headings the degrees written are the shortest decimal that converts back to the very same
radians; a heading set in radians elsewhere (``atan2``, a UI) may have no such degree value,
because doubles near 180 are sparser than 1/57.3 of those near pi, and then comes back within
one ulp. ``Map.extras`` is not part of the format and is not written.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from core.maps.errors import MapFormatError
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
from core.maps.schema import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CircleDoc,
    MapDocument,
    PolygonDoc,
    PolylineDoc,
    RectangleDoc,
    describe_errors,
)
from core.maps.validate import fmt_num, validate_map

__all__ = ["dumps_map", "map_from_dict", "map_to_dict"]


def map_from_dict(d: Mapping[str, Any], *, source: str = "") -> Map:
    """Read a parsed nfnav JSON document into a validated :class:`Map`.

    ``source`` (a file name) prefixes error messages. Raises :class:`MapFormatError`.
    """
    if not isinstance(d, Mapping):
        raise MapFormatError(
            f"(document): must be a JSON object {{...}}, got {type(d).__name__}", source=source
        )
    version = d.get("version")
    if isinstance(version, int) and not isinstance(version, bool) and version != FORMAT_VERSION:
        raise MapFormatError(
            f"version: this nfnav reads version {FORMAT_VERSION} maps, got {version}; "
            "use a newer nfnav or convert the file",
            source=source,
        )
    try:
        doc = MapDocument.model_validate(dict(d))
    except ValidationError as exc:
        raise MapFormatError(describe_errors(exc), source=source) from None
    problems: list[str] = []
    obstacles = tuple(_obstacle(i, o, problems) for i, o in enumerate(doc.obstacles))
    b = doc.bounds
    m = Map(
        name=doc.name,
        bounds=Bounds(b.xmin, b.ymin, b.xmax, b.ymax),
        obstacles=obstacles,
        starts=tuple(StartPose(s.name, s.x, s.y, math.radians(s.heading_deg)) for s in doc.starts),
        goals=tuple(Goal(g.name, g.x, g.y) for g in doc.goals),
        access_points=tuple(
            AccessPoint(a.name, a.x, a.y, a.p0_dbm, a.gamma, a.sigma_db) for a in doc.access_points
        ),
        scenarios=tuple(Scenario(s.start, s.goal) for s in doc.scenarios),
        boundary_walls=doc.boundary_walls,
        robot=doc.robot,
        description=doc.description,
        source=doc.source,
    )
    problems.extend(validate_map(m))
    if problems:
        raise MapFormatError(problems, source=source)
    return m


def _obstacle(
    i: int, o: PolygonDoc | RectangleDoc | PolylineDoc | CircleDoc, problems: list[str]
) -> Obstacle:
    if isinstance(o, RectangleDoc):
        (x0, y0), (x1, y1) = o.min, o.max
        if not (x0 < x1 and y0 < y1):
            problems.append(
                f"obstacles[{i}]: rectangle max [{fmt_num(x1)}, {fmt_num(y1)}] must exceed min "
                f"[{fmt_num(x0)}, {fmt_num(y0)}] in both x and y; min is the lower-left corner"
            )
        return rectangle(x0, y0, x1, y1, id=o.id)
    if isinstance(o, CircleDoc):
        return Obstacle("circle", (o.center,), radius_m=o.radius_m, id=o.id)
    if isinstance(o, PolylineDoc):
        return Obstacle("polyline", tuple(o.points), thickness_m=o.thickness_m, id=o.id)
    return Obstacle("polygon", tuple(o.points), id=o.id)


def _heading_deg(heading_rad: float) -> float:
    """Degrees that read back as ``heading_rad``: exactly when possible, shortest first."""
    deg = math.degrees(heading_rad)
    for digits in range(16):
        candidate = round(deg, digits)
        if math.radians(candidate) == heading_rad:
            return candidate
    # radians() is monotonic: try the neighbours of the direct conversion.
    for candidate in (math.nextafter(deg, -math.inf), math.nextafter(deg, math.inf)):
        if math.radians(candidate) == heading_rad:
            return candidate
    return deg


def _xy(p: Point) -> list[float]:
    return [p[0], p[1]]


def _obstacle_dict(o: Obstacle) -> dict[str, Any]:
    if o.kind == "circle":
        out: dict[str, Any] = {"type": "circle", "center": _xy(o.points[0]), "radius_m": o.radius_m}
    elif o.kind == "polyline":
        out = {"type": "polyline", "points": [_xy(p) for p in o.points]}
        out["thickness_m"] = o.thickness_m
    else:
        out = {"type": "polygon", "points": [_xy(p) for p in o.points]}
    if o.id:
        out["id"] = o.id
    return out


def map_to_dict(m: Map) -> dict[str, Any]:
    """The map as an nfnav JSON document (plain dicts, lists, strings and numbers)."""
    b = m.bounds
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": m.name,
        "description": m.description,
        "source": m.source,
        "robot": m.robot,
        "bounds": {"xmin": b.xmin_m, "ymin": b.ymin_m, "xmax": b.xmax_m, "ymax": b.ymax_m},
        "boundary_walls": m.boundary_walls,
        "obstacles": [_obstacle_dict(o) for o in m.obstacles],
        "starts": [
            {"name": s.name, "x": s.x_m, "y": s.y_m, "heading_deg": _heading_deg(s.heading_rad)}
            for s in m.starts
        ],
        "goals": [{"name": g.name, "x": g.x_m, "y": g.y_m} for g in m.goals],
        "scenarios": [{"start": s.start, "goal": s.goal} for s in m.scenarios],
        "access_points": [
            {
                "name": a.name,
                "x": a.x_m,
                "y": a.y_m,
                "p0_dbm": a.p0_dbm,
                "gamma": a.gamma,
                "sigma_db": a.sigma_db,
            }
            for a in m.access_points
        ],
    }


def dumps_map(m: Map) -> str:
    """The map as JSON text: one top-level field per line, one list item per line.

    Diff-friendly and compact even for bitmap imports with thousands of obstacles.
    """
    d = map_to_dict(m)
    parts = []
    for key, value in d.items():
        if isinstance(value, list) and value:
            items = ",\n".join(f"    {json.dumps(item, allow_nan=False)}" for item in value)
            parts.append(f"  {json.dumps(key)}: [\n{items}\n  ]")
        else:
            parts.append(f"  {json.dumps(key)}: {json.dumps(value, allow_nan=False)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"
