"""Import an ARIA / MobileSim ``2D-Map`` text file (``.map``).

The file is in millimetres and degrees, x right, y up; the map keeps metres and radians.

- Header ``MinPos: x y`` / ``MaxPos: x y`` (and ``LineMinPos`` / ``LineMaxPos`` when present)
  give the bounds: their union, so every wall segment lies inside.
- After ``LINES``: wall segments ``x1 y1 x2 y2`` -> polylines
  (``AriaImportOptions.wall_thickness_m`` thick, 0.05 m by default).
- After ``DATA``: obstacle points ``x y`` on a lattice of ``Resolution`` mm (when the header
  does not say: ``AriaImportOptions.default_lattice_mm``, 20 mm). Each point is the centre of
  one lattice cell; the cells are merged into axis-aligned rectangles
  (:func:`core.maps.raster.merge_rectangles`).
- ``Cairn:`` annotations, ``Cairn: Type x y th "desc" ICON "name" [x1 y1 x2 y2]``:
  ``Goal``/``GoalWithHeading`` and types declared by ``MapInfo: GoalType`` -> goals;
  ``RobotHome``/``Dock`` and types declared by ``MapInfo: DockType`` -> starts, heading ``th``;
  ``ForbiddenLine`` -> a wall polyline (these close gaps in outer walls);
  ``Sim.BoxObstacle`` -> a rectangle, rotated by ``th`` about ``(x, y)`` when non-zero.
  Other cairns are counted in ``extras["ignored_cairns"]``. Names repeat in real files, so a
  repeated name gets a ``_2``, ``_3``... suffix; an empty name becomes the cairn type.

The map draws its own walls, so ``boundary_walls`` is false. Positions must lie within
:data:`~core.maps.validate.COORDINATE_LIMIT_M` of the origin and ``Resolution`` be at least
:data:`~core.maps.validate.MIN_CELL_M`; a zero-length ``ForbiddenLine`` or an empty
``Sim.BoxObstacle`` has no extent and is skipped (counted in ``extras``). Lines are counted
as editors count them (``\n``, ``\r\n`` or ``\r`` ends a line).
"""

from __future__ import annotations

import math
import re
import shlex
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.maps.errors import MapFileNotFoundError, MapFormatError, shown
from core.maps.geometry import polygon_area, polygon_self_intersection
from core.maps.model import Bounds, Goal, Map, Obstacle, Point, StartPose
from core.maps.raster import merge_cells
from core.maps.validate import COORDINATE_LIMIT_M, MIN_CELL_M

__all__ = ["AriaImportOptions", "import_aria_map", "parse_aria_map"]
_MM_PER_M = 1000.0
_LIMIT_MM = COORDINATE_LIMIT_M * _MM_PER_M
_LINE_BREAK = re.compile(r"\r\n|\r|\n")

_GOAL_TYPES = {"Goal", "GoalWithHeading"}
_START_TYPES = {"RobotHome", "Dock"}


@dataclass(frozen=True, slots=True)
class AriaImportOptions:
    """How to turn an ARIA map's lines and points into solid obstacles.

    ``wall_thickness_m``: thickness given to ``LINES`` segments and ``ForbiddenLine`` cairns
    (the file's lines have none). ``default_lattice_mm``: the ``DATA`` point spacing when the
    header has no ``Resolution`` (ARIA's own default).
    """

    wall_thickness_m: float = 0.05
    default_lattice_mm: float = 20.0


@dataclass
class _Parsed:
    header: dict[str, list[str]] = field(default_factory=dict)
    cairns: list[tuple[int, list[str]]] = field(default_factory=list)
    lines_mm: list[tuple[float, float, float, float]] = field(default_factory=list)
    points_mm: list[tuple[float, float]] = field(default_factory=list)
    goal_types: set[str] = field(default_factory=lambda: set(_GOAL_TYPES))
    start_types: set[str] = field(default_factory=lambda: set(_START_TYPES))


def _numbers(
    text: str, count: int, where: str, src: str, *, positions: bool = False
) -> list[float]:
    """``count`` finite numbers; ``positions``: millimetres within the coordinate limit."""
    parts = text.split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        shown_text = text.strip()
        shown_text = shown_text if len(shown_text) <= 80 else shown_text[:77] + "..."
        raise MapFormatError(f"{where}: expected {count} numbers, got {shown_text!r}", source=src)
    if positions and not all(abs(v) <= _LIMIT_MM for v in values):
        raise MapFormatError(
            f"{where}: a position beyond +-{_LIMIT_MM:g} mm ({COORDINATE_LIMIT_M:g} m) in "
            f"{text.strip()[:80]!r}; ARIA maps are in millimetres around their origin",
            source=src,
        )
    return values


def _parse(text: str, src: str) -> _Parsed:
    lines = _LINE_BREAK.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    if not lines or not lines[0].strip().startswith("2D-Map"):
        first = lines[0].strip() if lines else ""
        raise MapFormatError(
            f"line 1: expected the '2D-Map' signature, got {first[:40]!r}; is this an ARIA map?",
            source=src,
        )
    out = _Parsed()
    section = "header"
    for number, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line:
            continue
        if line in ("LINES", "DATA"):
            section = line
            continue
        where = f"line {number}"
        if section == "LINES":
            x1, y1, x2, y2 = _numbers(line, 4, where, src, positions=True)
            out.lines_mm.append((x1, y1, x2, y2))
        elif section == "DATA":
            x, y = _numbers(line, 2, where, src, positions=True)
            out.points_mm.append((x, y))
        else:
            key, sep, rest = line.partition(":")
            if not sep:
                raise MapFormatError(
                    f"{where}: expected 'Key: value', got {line[:60]!r}", source=src
                )
            try:
                tokens = shlex.split(rest)
            except ValueError as exc:
                raise MapFormatError(f"{where}: {exc} in {line[:60]!r}", source=src) from exc
            if key == "Cairn":
                out.cairns.append((number, tokens))
            elif key == "MapInfo":
                _declare_type(tokens, out)
            else:
                out.header[key] = tokens
    return out


def _declare_type(tokens: list[str], out: _Parsed) -> None:
    """``MapInfo: DockType Name=DockPioneer ...`` declares more start (or goal) cairn types."""
    if not tokens or tokens[0] not in ("DockType", "GoalType"):
        return
    for token in tokens[1:]:
        if token.startswith("Name="):
            target = out.start_types if tokens[0] == "DockType" else out.goal_types
            target.add(token.removeprefix("Name="))


def _rotate_about(p: Point, centre: Point, angle_rad: float) -> Point:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    dx, dy = p[0] - centre[0], p[1] - centre[1]
    return (centre[0] + c * dx - s * dy, centre[1] + s * dx + c * dy)


def _unique(name: str, used: Counter[str]) -> str:
    used[name] += 1
    return name if used[name] == 1 else f"{name}_{used[name]}"


def import_aria_map(
    path: str | Path, *, name: str | None = None, options: AriaImportOptions | None = None
) -> Map:
    """Read an ARIA ``.map`` file into a :class:`Map`."""
    path = Path(path)
    if not path.is_file():
        raise MapFileNotFoundError(str(path))
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise MapFormatError(f"cannot read the file ({exc})", source=str(path)) from exc
    stem = path.stem if name is None else name
    return parse_aria_map(text, name=stem, source=path.name, options=options)


def parse_aria_map(
    text: str, *, name: str, source: str = "", options: AriaImportOptions | None = None
) -> Map:
    """The map described by the text of an ARIA ``.map`` file."""
    opts = AriaImportOptions() if options is None else options
    p = _parse(text, source)
    corners: list[float] = []
    for lo_key, hi_key in (("MinPos", "MaxPos"), ("LineMinPos", "LineMaxPos")):
        if lo_key in p.header and hi_key in p.header:
            lo = _numbers(" ".join(p.header[lo_key]), 2, lo_key, source, positions=True)
            hi = _numbers(" ".join(p.header[hi_key]), 2, hi_key, source, positions=True)
            corners += [*lo, *hi]
    if not corners:
        raise MapFormatError(
            "header: MinPos and MaxPos are missing; the map's extent is unknown", source=source
        )
    xs, ys = corners[0::2], corners[1::2]
    bounds = Bounds(
        min(xs) / _MM_PER_M, min(ys) / _MM_PER_M, max(xs) / _MM_PER_M, max(ys) / _MM_PER_M
    )

    obstacles: list[Obstacle] = []
    skipped = 0
    for x1, y1, x2, y2 in p.lines_mm:
        line = _wall((x1, y1), (x2, y2), opts.wall_thickness_m)
        if line.points[0] == line.points[1]:
            skipped += 1  # a zero-length wall (in metres) has no extent
            continue
        obstacles.append(line)

    lattice_mm = opts.default_lattice_mm
    if "Resolution" in p.header:
        lattice_mm = _numbers(" ".join(p.header["Resolution"]), 1, "Resolution", source)[0]
        if lattice_mm <= 0:
            raise MapFormatError(f"Resolution: must be > 0 mm, got {lattice_mm}", source=source)
        if lattice_mm < MIN_CELL_M * _MM_PER_M:
            raise MapFormatError(
                f"Resolution: {lattice_mm:g} mm is below {MIN_CELL_M * _MM_PER_M:g} mm; "
                "the resolution is in millimetres",
                source=source,
            )
    cells = _point_cells(p.points_mm, lattice_mm)
    if cells and not all(
        abs(v) <= COORDINATE_LIMIT_M for o in cells for point in o.points for v in point
    ):
        raise MapFormatError(
            f"Resolution: cells of {lattice_mm:g} mm around the DATA points reach beyond "
            f"+-{COORDINATE_LIMIT_M:g} m; the resolution is in millimetres",
            source=source,
        )
    obstacles += cells
    n_point_rects = len(obstacles) - (len(p.lines_mm) - skipped)

    starts: list[StartPose] = []
    goals: list[Goal] = []
    ignored: Counter[str] = Counter()
    used_starts: Counter[str] = Counter()
    used_goals: Counter[str] = Counter()
    degenerate = 0
    for number, tokens in p.cairns:
        where = f"line {number}"
        if len(tokens) < 7 or tokens[5] != "ICON":
            raise MapFormatError(
                f'{where}: expected Cairn: Type x y th "desc" ICON "name" ..., got {shown(tokens)}',
                source=source,
            )
        kind = tokens[0]
        x, y = _numbers(" ".join(tokens[1:3]), 2, where, source, positions=True)
        (th_deg,) = _numbers(tokens[3], 1, where, source)
        label = tokens[6] or kind
        if kind in p.goal_types:
            goals.append(Goal(_unique(label, used_goals), x / _MM_PER_M, y / _MM_PER_M))
        elif kind in p.start_types:
            start = StartPose(
                _unique(label, used_starts), x / _MM_PER_M, y / _MM_PER_M, math.radians(th_deg)
            )
            starts.append(start)
        elif kind in ("ForbiddenLine", "Sim.BoxObstacle"):
            ax, ay, bx, by = _numbers(" ".join(tokens[7:11]), 4, where, source, positions=True)
            theta = math.radians(th_deg)
            if kind == "ForbiddenLine":
                a = _rotate_about((ax, ay), (x, y), theta)
                b = _rotate_about((bx, by), (x, y), theta)
                shape = _wall(a, b, opts.wall_thickness_m, id=f"forbidden_line_{number}")
            else:
                box = [(min(ax, bx), min(ay, by)), (max(ax, bx), min(ay, by))]
                box += [(max(ax, bx), max(ay, by)), (min(ax, bx), max(ay, by))]
                pts = tuple(_mm_to_m(_rotate_about(q, (x, y), theta)) for q in box)
                shape = Obstacle("polygon", pts, id=f"box_{number}")
            if _degenerate(shape):
                degenerate += 1  # no extent (once in metres): nothing to collide with
                continue
            obstacles.append(shape)
        else:
            ignored[kind] += 1

    return Map(
        name=name,
        bounds=bounds,
        obstacles=tuple(obstacles),
        starts=tuple(starts),
        goals=tuple(goals),
        boundary_walls=False,
        description=f"ARIA map {source}" if source else "ARIA map",
        source=source,
        extras={
            "importer": "aria_map",
            "lines": len(p.lines_mm) - skipped,
            "zero_length_lines_skipped": skipped,
            "points": len(p.points_mm),
            "lattice_mm": lattice_mm,
            "point_rectangles": n_point_rects,
            "ignored_cairns": dict(ignored),
            "degenerate_cairns_skipped": degenerate,
        },
    )


def _degenerate(o: Obstacle) -> bool:
    """A line of zero length, or a box that is not a simple polygon of non-zero area (a box
    a fraction of a nanometre wide collapses when rotated and rounded)."""
    if o.kind == "polyline":
        return o.points[0] == o.points[1]
    return (
        len(set(o.points)) < len(o.points)
        or polygon_area([(x - o.points[0][0], y - o.points[0][1]) for x, y in o.points]) == 0.0
        or polygon_self_intersection(o.points) is not None
    )


def _mm_to_m(p: Point) -> Point:
    return (p[0] / _MM_PER_M, p[1] / _MM_PER_M)


def _wall(a_mm: Point, b_mm: Point, thickness_m: float, id: str = "") -> Obstacle:
    return Obstacle("polyline", (_mm_to_m(a_mm), _mm_to_m(b_mm)), thickness_m, id=id)


def _point_cells(points_mm: list[tuple[float, float]], lattice_mm: float) -> list[Obstacle]:
    """Lattice cells centred on the points, merged into rectangles (metres)."""
    if not points_mm:
        return []
    pts = np.asarray(points_mm, dtype=np.float64)
    x_ref, y_ref = pts[:, 0].min(), pts[:, 1].min()
    # Row = lattice step in y from the lowest point, so rows grow northwards here.
    cols = np.rint((pts[:, 0] - x_ref) / lattice_mm).astype(np.int64)
    rows = np.rint((pts[:, 1] - y_ref) / lattice_mm).astype(np.int64)
    half = 0.5 * lattice_mm
    out = []
    # Sparse: points far apart (a stray point kilometres away) need no raster between them.
    for r0, r1, c0, c1 in merge_cells(rows, cols):
        xa = (x_ref + c0 * lattice_mm - half) / _MM_PER_M
        xb = (x_ref + c1 * lattice_mm - half) / _MM_PER_M
        ya = (y_ref + r0 * lattice_mm - half) / _MM_PER_M
        yb = (y_ref + r1 * lattice_mm - half) / _MM_PER_M
        out.append(Obstacle("polygon", ((xa, ya), (xb, ya), (xb, yb), (xa, yb))))
    return out
