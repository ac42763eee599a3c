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
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from core.maps.errors import MapFileNotFoundError, MapFormatError
from core.maps.imageio import read_image_u8
from core.maps.model import Bounds, Map, Obstacle, Point
from core.maps.raster import merge_rectangles

__all__ = ["import_ros_map"]

_KNOWN_KEYS = {
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
}


def _number(meta: dict[str, Any], key: str, default: float | None, src: str) -> float:
    value = meta.get(key, default)
    if value is None:
        raise MapFormatError(f"{key}: required field is missing; add it", source=src)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapFormatError(f"{key}: must be a finite number, got {value!r}", source=src)
    return float(value)


def import_ros_map(path: str | Path, *, name: str | None = None) -> Map:
    """Read a ``map_server`` YAML file and its image into a :class:`Map`."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise MapFileNotFoundError(src)
    try:
        meta = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise MapFormatError(f"not valid YAML: {exc}", source=src) from exc
    if not isinstance(meta, dict):
        raise MapFormatError("must be a YAML mapping with image, resolution, origin", source=src)
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise MapFormatError(f"image: must be the image file name, got {image!r}", source=src)
    res = _number(meta, "resolution", None, src)
    if res <= 0:
        raise MapFormatError(f"resolution: must be > 0 metres per pixel, got {res!r}", source=src)
    origin = meta.get("origin")
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)
    ):
        raise MapFormatError(f"origin: must be [x, y, yaw], got {origin!r}", source=src)
    ox, oy, yaw = (float(v) for v in origin)
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapFormatError(f"negate: must be 0 or 1, got {negate!r}", source=src)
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
            f"mode: {mode!r} is not supported (trinary or scale); raw occupancy values "
            "carry no thresholds to classify by",
            source=src,
        )

    pixels = read_image_u8((path.parent / image) if not Path(image).is_absolute() else Path(image))
    n_channels = pixels.shape[2]
    colour = pixels[:, :, :3] if n_channels >= 3 else pixels[:, :, :1]
    grey = colour.astype(np.float64).mean(axis=2)
    occupancy = grey / 255.0 if negate else (255.0 - grey) / 255.0
    occupied = occupancy > occupied_thresh
    unknown = (occupancy >= free_thresh) & ~occupied
    h_px, w_px = occupied.shape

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
    ignored = sorted(set(meta) - _KNOWN_KEYS)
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
