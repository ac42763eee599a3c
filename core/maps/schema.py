"""The nfnav JSON map document (version 1) as pydantic models, and readable errors.

These models check the *shape* of a document: required fields, types, finite numbers, simple
ranges, and no unknown keys. Cross-field rules (positions inside the bounds, names that
resolve, simple polygons) live in :mod:`core.maps.validate`, which works on the final
:class:`~core.maps.model.Map`. Units are those of the file: metres, and degrees for
``heading_deg``. See ``docs/map-format.md`` for the field reference.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict, ValidationError

from core.maps.errors import shown

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "OBSTACLE_TYPES", "MapDocument", "describe_errors"]

_PLAIN_KEY = re.compile(r"[A-Za-z0-9_\-]{1,60}")
FORMAT_NAME = "nfnav-map"
FORMAT_VERSION = 1
OBSTACLE_TYPES = ("polygon", "rectangle", "polyline", "circle")

# Strict: "1.5" or true are not numbers; ints are accepted as floats. No NaN or infinity.
Number = Annotated[float, Strict(), AllowInfNan(False)]
PositiveNumber = Annotated[Number, Field(gt=0)]
Text = Annotated[str, Strict()]
XY = tuple[Number, Number]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BoundsDoc(_Strict):
    xmin: Number
    ymin: Number
    xmax: Number
    ymax: Number


class PolygonDoc(_Strict):
    type: Literal["polygon"]
    points: list[XY]
    id: Text = ""


class RectangleDoc(_Strict):
    type: Literal["rectangle"]
    min: XY
    max: XY
    id: Text = ""


class PolylineDoc(_Strict):
    type: Literal["polyline"]
    points: list[XY]
    thickness_m: PositiveNumber = 0.1
    id: Text = ""


class CircleDoc(_Strict):
    type: Literal["circle"]
    center: XY
    radius_m: PositiveNumber
    id: Text = ""


ObstacleDoc = Annotated[
    PolygonDoc | RectangleDoc | PolylineDoc | CircleDoc, Field(discriminator="type")
]


class StartDoc(_Strict):
    name: Text
    x: Number
    y: Number
    heading_deg: Number = 0.0


class GoalDoc(_Strict):
    name: Text
    x: Number
    y: Number


class ScenarioDoc(_Strict):
    start: Text
    goal: Text


class AccessPointDoc(_Strict):
    name: Text
    x: Number
    y: Number
    p0_dbm: Number = -25.0
    gamma: PositiveNumber = 2.0
    sigma_db: Annotated[Number, Field(ge=0)] = 3.0


class MapDocument(_Strict):
    format: Literal["nfnav-map"]
    version: Annotated[int, Strict()]
    name: Text
    description: Text = ""
    source: Text = ""
    robot: Text = "p3at"
    bounds: BoundsDoc
    boundary_walls: Annotated[bool, Strict()] = True
    obstacles: list[ObstacleDoc] = []
    starts: list[StartDoc] = []
    goals: list[GoalDoc] = []
    scenarios: list[ScenarioDoc] = []
    access_points: list[AccessPointDoc] = []


def _model_at(loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The document model that owns the object at ``loc`` (for listing allowed keys)."""
    lists: dict[str, type[BaseModel]] = {
        "starts": StartDoc,
        "goals": GoalDoc,
        "scenarios": ScenarioDoc,
        "access_points": AccessPointDoc,
    }
    by_tag: dict[str, type[BaseModel]] = {
        "polygon": PolygonDoc,
        "rectangle": RectangleDoc,
        "polyline": PolylineDoc,
        "circle": CircleDoc,
    }
    if loc == ():
        return MapDocument
    if loc == ("bounds",):
        return BoundsDoc
    if len(loc) == 2 and isinstance(loc[0], str) and loc[0] in lists:
        return lists[loc[0]]
    if len(loc) == 3 and loc[0] == "obstacles" and isinstance(loc[2], str):
        return by_tag.get(loc[2])
    return None


def _path(loc: tuple[int | str, ...]) -> str:
    """``('obstacles', 2, 'radius_m')`` -> ``obstacles[2].radius_m``."""
    out = ""
    for part in loc:
        if isinstance(part, str) and not _PLAIN_KEY.fullmatch(part):
            out += f"[{shown(part, 60)}]"  # a key from the file: blank, invisible or long
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out or "(document)"


def _describe(error: Any) -> str:
    loc: tuple[int | str, ...] = tuple(error["loc"])
    full_loc = loc
    # A discriminated union inserts the tag ("circle") after the list index; users never
    # write it, so drop it from the path they see.
    if len(loc) >= 3 and loc[0] == "obstacles" and loc[2] in OBSTACLE_TYPES:
        loc = loc[:2] + loc[3:]
    kind = error["type"]
    ctx = error.get("ctx") or {}
    got = error.get("input")
    where = _path(loc)
    types = ", ".join(OBSTACLE_TYPES)
    if kind == "missing":
        return f"{where}: required field is missing; add it"
    if kind == "extra_forbidden":
        owner = _model_at(full_loc[:-1])
        allowed = f" (allowed: {', '.join(owner.model_fields)})" if owner else ""
        return f"{where}: unknown field{allowed}; remove it or fix its spelling"
    if kind == "union_tag_invalid":
        return f"{where}.type: unknown obstacle type {shown(ctx.get('tag'))} (types: {types})"
    if kind == "union_tag_not_found":
        return f"{where}.type: required field is missing; add one of: {types}"
    if kind == "literal_error":
        return f"{where}: must be {ctx.get('expected')}, got {shown(got)}"
    if kind == "greater_than":
        return f"{where}: must be > {_num(ctx.get('gt'))}, got {shown(got)}"
    if kind == "greater_than_equal":
        return f"{where}: must be >= {_num(ctx.get('ge'))}, got {shown(got)}"
    if kind in ("float_type", "float_parsing", "finite_number"):
        return f"{where}: must be a finite number, got {shown(got)}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"{where}: must be an integer, got {shown(got)}"
    if kind == "string_type":
        return f"{where}: must be a string, got {shown(got)}"
    if kind == "bool_type":
        return f"{where}: must be true or false, got {shown(got)}"
    if kind in ("list_type", "tuple_type"):
        what = "a point [x, y]" if _is_point(loc) else "a list"
        return f"{where}: must be {what}, got {shown(got)}"
    if kind in ("too_long", "too_short") and _is_point(loc):
        return f"{where}: must be a point [x, y] (two numbers), got {shown(got)}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"{where}: must be an object {{...}}, got {shown(got)}"
    return f"{where}: {error['msg']}, got {shown(got)}"


def _is_point(loc: tuple[int | str, ...]) -> bool:
    return bool(loc) and (
        loc[-1] in ("center", "min", "max")
        or (len(loc) >= 2 and loc[-2] == "points" and isinstance(loc[-1], int))
    )


def _num(value: object) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def describe_errors(exc: ValidationError) -> list[str]:
    """One readable sentence per pydantic error: field path, what is wrong, the bad value."""
    return [_describe(e) for e in exc.errors()]
