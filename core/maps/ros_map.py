"""Import a ROS ``map_server`` map: a YAML file beside an image (usually PGM).

YAML fields (as ``map_server`` reads them): ``image`` (path, relative to the YAML file),
``resolution`` (metres per pixel), ``origin`` ``[x, y, yaw]`` (the pose of the lower-left
corner of the lower-left pixel in the world; yaw in radians, counter-clockwise), ``negate``
(0/1), ``occupied_thresh`` (default 0.65), ``free_thresh`` (default 0.196) and ``mode``
(``trinary`` or ``scale``; both classify the same way here; ``raw`` is refused).

A pixel of grey value ``v`` (colour pixels: the mean of R, G, B) has occupancy
``p = (255 - v) / 255``, or ``v / 255`` when ``negate`` is 1; it is an obstacle when
``p > occupied_thresh``. Free (``p < free_thresh``) and unknown cells (in between) are not
obstacles. Image row 0 is the top, so rows flip: pixel (column c, row r) of an ``H``-row
image covers ``[c, c+1) x [H-1-r, H-r)`` times ``resolution`` in the map frame, which is then
rotated by ``yaw`` about and shifted to ``origin``. The map draws its own walls, so
``boundary_walls`` is false; the bounds enclose the (rotated) image.

Limits: ``resolution`` at least :data:`~core.maps.validate.MIN_CELL_M`; the origin and the
image's extent within :data:`~core.maps.validate.COORDINATE_LIMIT_M`; the image at most
``max_pixels`` pixels (checked before decoding, :mod:`core.maps.imageio`); the YAML file at
most :data:`MAX_YAML_BYTES` (``map_server`` files are a few lines).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from core.maps.errors import MapFileNotFoundError, MapFormatError, shown
from core.maps.imageio import DEFAULT_MAX_PIXELS, read_image_u8
from core.maps.model import Bounds, Map, Obstacle, Point
from core.maps.raster import merge_rectangles
from core.maps.validate import COORDINATE_LIMIT_M, MIN_CELL_M

__all__ = ["MAX_YAML_BYTES", "import_ros_map"]

MAX_YAML_BYTES = 64 * 1024
"""A ``map_server`` YAML longer than this is refused unread."""

# libyaml's loader where PyYAML has it: fast, and it refuses deep nesting itself (the pure
# Python parser recurses and takes seconds to fail on a few thousand brackets).
_YamlLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_KNOWN_KEYS = {
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
}


def _finite(value: object) -> float | None:
    """``value`` as a finite float, ``None`` when it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)  # a huge YAML integer overflows here
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def _number(meta: dict[Any, Any], key: str, default: float | None, src: str) -> float:
    value = meta.get(key, default)
    if value is None:
        raise MapFormatError(f"{key}: required field is missing; add it", source=src)
    number = _finite(value)
    if number is None:
        raise MapFormatError(f"{key}: must be a finite number, got {shown(value)}", source=src)
    return number


def _read_yaml(path: Path, src: str) -> object:
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:
            raise MapFormatError(
                f"(file): {size} bytes is more than the {MAX_YAML_BYTES} a map_server YAML "
                "needs; is it the map's YAML?",
                source=src,
            )
        raw = path.read_bytes()
    except OSError as exc:
        raise MapFormatError(f"cannot read the file ({exc})", source=src) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MapFormatError(
            f"byte {exc.start}: not UTF-8 text; is this the map's YAML file?", source=src
        ) from None
    try:
        return yaml.load(text, Loader=_YamlLoader)  # a safe loader (above)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = "(document)" if mark is None else f"line {mark.line + 1} column {mark.column + 1}"
        what = getattr(exc, "problem", None) or str(exc)
        raise MapFormatError(f"{where}: not valid YAML ({str(what)[:200]})", source=src) from None
    except (ValueError, TypeError, OverflowError, RecursionError) as exc:
        # The safe constructor's own failures: an impossible date (2001-02-30), an integer
        # past Python's 4300-digit limit, nesting past the recursion limit.
        raise MapFormatError(
            f"(document): not valid YAML, a value cannot be read ({type(exc).__name__}: "
            f"{str(exc)[:120]})",
            source=src,
        ) from None


def _classify(
    pixels: np.ndarray, negate: bool, occupied_thresh: float, free_thresh: float
) -> tuple[np.ndarray, np.ndarray]:
    """Occupied and unknown masks of the image (see the module docstring).

    The occupancy of every possible channel sum is worked out once (at most 766 values)
    and looked up, so a large image needs two bytes a pixel rather than a float array per
    channel.
    """
    n = 3 if pixels.shape[2] >= 3 else 1
    total = pixels[:, :, :n].sum(axis=2, dtype=np.uint16)
    grey = np.arange(255 * n + 1, dtype=np.float64) / n  # the mean of each possible sum
    occupancy = grey / 255.0 if negate else (255.0 - grey) / 255.0
    occupied_lut = occupancy > occupied_thresh
    unknown_lut = (occupancy >= free_thresh) & ~occupied_lut
    return occupied_lut[total], unknown_lut[total]


def import_ros_map(
    path: str | Path, *, name: str | None = None, max_pixels: int = DEFAULT_MAX_PIXELS
) -> Map:
    """Read a ``map_server`` YAML file and its image into a :class:`Map`.

    ``max_pixels`` caps the image's width x height (checked before decoding)."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise MapFileNotFoundError(src)
    meta = _read_yaml(path, src)
    if not isinstance(meta, dict):
        raise MapFormatError(
            "(document): must be a YAML mapping with image, resolution, origin", source=src
        )
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise MapFormatError(f"image: must be the image file name, got {shown(image)}", source=src)
    res = _number(meta, "resolution", None, src)
    if res <= 0:
        raise MapFormatError(f"resolution: must be > 0 metres per pixel, got {res!r}", source=src)
    if res < MIN_CELL_M:
        raise MapFormatError(
            f"resolution: {res!r} m per pixel is below {MIN_CELL_M:g} m; is it in metres?",
            source=src,
        )
    origin = meta.get("origin")
    numbers = [_finite(v) for v in origin] if isinstance(origin, list) else []
    if len(numbers) != 3 or None in numbers:
        raise MapFormatError(
            f"origin: must be [x, y, yaw], three finite numbers, got {shown(origin)}", source=src
        )
    ox, oy, yaw = (float(v) for v in numbers if v is not None)
    if max(abs(ox), abs(oy)) > COORDINATE_LIMIT_M:
        raise MapFormatError(
            f"origin: [{ox!r}, {oy!r}] is beyond +-{COORDINATE_LIMIT_M:g} m; "
            "the origin is in metres",
            source=src,
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapFormatError(f"negate: must be 0 or 1, got {shown(negate)}", source=src)
    occupied_thresh = _number(meta, "occupied_thresh", 0.65, src)
    free_thresh = _number(meta, "free_thresh", 0.196, src)
    if not 0.0 <= free_thresh <= occupied_thresh <= 1.0:
        raise MapFormatError(
            f"thresholds: need 0 <= free_thresh <= occupied_thresh <= 1, got "
            f"free_thresh={free_thresh}, occupied_thresh={occupied_thresh}",
            source=src,
        )
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale"):
        raise MapFormatError(
            f"mode: {shown(mode)} is not supported (trinary or scale); raw occupancy values "
            "carry no thresholds to classify by",
            source=src,
        )

    pixels = read_image_u8(path.parent / image, max_pixels=max_pixels)
    h_px, w_px = pixels.shape[:2]
    extent_m = max(w_px, h_px) * res
    if max(abs(ox), abs(oy)) + extent_m * math.sqrt(2.0) > COORDINATE_LIMIT_M:
        raise MapFormatError(
            f"resolution: {w_px} x {h_px} pixels at {res:g} m reach beyond "
            f"+-{COORDINATE_LIMIT_M:g} m of the origin; is the resolution in metres?",
            source=src,
        )
    occupied, unknown = _classify(pixels, bool(negate), occupied_thresh, free_thresh)

    cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)

    def to_world(col: int, row_from_bottom: int) -> Point:
        lx, ly = col * res, row_from_bottom * res
        return (ox + cos_yaw * lx - sin_yaw * ly, oy + sin_yaw * lx + cos_yaw * ly)

    obstacles = []
    for r0, r1, c0, c1 in merge_rectangles(occupied):
        bottom, top = h_px - r1, h_px - r0
        corners = (to_world(c0, bottom), to_world(c1, bottom), to_world(c1, top), to_world(c0, top))
        obstacles.append(Obstacle("polygon", corners))
    frame = [to_world(0, 0), to_world(w_px, 0), to_world(w_px, h_px), to_world(0, h_px)]
    xs = [p[0] for p in frame]
    ys = [p[1] for p in frame]
    ignored = sorted(str(k)[:60] for k in set(meta) - _KNOWN_KEYS)
    return Map(
        name=path.stem if name is None else name,
        bounds=Bounds(min(xs), min(ys), max(xs), max(ys)),
        obstacles=tuple(obstacles),
        boundary_walls=False,
        description=f"ROS map_server map {path.name} ({w_px} x {h_px} px at {res:g} m)",
        source=path.name,
        extras={
            "importer": "ros_map_server",
            "image_px": (w_px, h_px),
            "resolution_m": res,
            "origin": (ox, oy, yaw),
            "unknown_cells": int(unknown.sum()),
            "rectangles": len(obstacles),
            "ignored_keys": ignored,
        },
    )
