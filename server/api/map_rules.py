"""What the API accepts as a live map, beyond the map format's own rules.

:func:`core.maps.validate_map` checks a map is well formed; a map the console drives on
must also be small enough to plan over. The navigator rasterises the whole map at its
planner's cells (0.1 m), so a map document with bounds of kilometres, or an obstacle at
1e308 m, would exhaust memory or overflow the rasteriser. Here: finite numbers, each side
of the bounds at most :data:`MAX_MAP_SIDE_M`, and obstacles and access points at most one
map size beyond the bounds (they may extend beyond them, see ``docs/map-format.md``).
"""

from __future__ import annotations

import math

from core.maps import Map, validate_map
from core.maps.validate import fmt_num
from server.errors import InvalidInputError

__all__ = ["MAX_MAP_SIDE_M", "checked_map", "extent_problems"]

MAX_MAP_SIDE_M = 500.0


def _near(x: float, lo: float, hi: float, reach: float) -> bool:
    return math.isfinite(x) and lo - reach <= x <= hi + reach


def extent_problems(m: Map) -> list[str]:
    """Every way ``m`` is too large to plan over, one sentence each (empty when fine)."""
    b = m.bounds
    if not all(math.isfinite(v) for v in (b.xmin_m, b.ymin_m, b.xmax_m, b.ymax_m)):
        return ["bounds: give finite numbers"]
    w, h = b.width_m, b.height_m
    if w > MAX_MAP_SIDE_M or h > MAX_MAP_SIDE_M:
        return [
            f"bounds: the map is {w:g} m x {h:g} m; the console plans over the "
            f"whole map, so keep each side at most {fmt_num(MAX_MAP_SIDE_M)} m (crop or split it)"
        ]
    reach = max(w, h, 1.0)
    out: list[str] = []
    for i, o in enumerate(m.obstacles):
        for j, (x, y) in enumerate(o.points):
            if not (_near(x, b.xmin_m, b.xmax_m, reach) and _near(y, b.ymin_m, b.ymax_m, reach)):
                out.append(
                    f"obstacles[{i}].points[{j}]: ({x:g}, {y:g}) is far outside the bounds; an "
                    f"obstacle may reach at most {fmt_num(reach)} m beyond them: move it closer"
                )
                break
        for name, size in (("radius_m", o.radius_m), ("thickness_m", o.thickness_m)):
            if not (math.isfinite(size) and size <= reach):
                out.append(f"obstacles[{i}].{name}: {size:g} m; give at most {fmt_num(reach)} m")
    for i, ap in enumerate(m.access_points):
        if not (
            _near(ap.x_m, b.xmin_m, b.xmax_m, reach) and _near(ap.y_m, b.ymin_m, b.ymax_m, reach)
        ):
            out.append(
                f"access_points[{i}]: ({ap.x_m:g}, {ap.y_m:g}) is far outside the bounds; put it "
                f"at most {fmt_num(reach)} m beyond them"
            )
    return out


def checked_map(m: Map) -> Map:
    """``m`` when it is valid and small enough to drive on, else :class:`InvalidInputError`
    (422) listing every problem."""
    problems = validate_map(m) + extent_problems(m)
    if problems:
        raise InvalidInputError("; ".join(problems))
    return m
