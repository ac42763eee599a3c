"""Read and write map files: the nfnav JSON format, and every importer behind one entry point.

:func:`load_map` picks the reader by the file's suffix:

========================  =====================================================
``.json``                 nfnav JSON map (:mod:`core.maps.jsonfmt`)
``.png``, ``.pgm``        Stage bitmap; needs ``size_m`` or ``resolution_m``
``.yaml``, ``.yml``       ROS ``map_server`` YAML + image
``.map``                  ARIA / MobileSim 2D-Map text
========================  =====================================================

All failures raise :class:`~core.maps.errors.MapFormatError` (a missing file the
:class:`~core.maps.errors.MapFileNotFoundError` subclass).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from core.atomic import write_atomic
from core.maps.aria_map import import_aria_map
from core.maps.errors import MapFileNotFoundError, MapFormatError, shown
from core.maps.imageio import DEFAULT_MAX_PIXELS
from core.maps.jsonfmt import dumps_map, map_from_dict
from core.maps.model import Map
from core.maps.ros_map import import_ros_map
from core.maps.stage_bitmap import import_stage_bitmap
from core.maps.validate import validate_map

__all__ = ["SUPPORTED_SUFFIXES", "load_map", "load_map_json", "parse_json_text", "save_map_json"]

SUPPORTED_SUFFIXES: Mapping[str, str] = MappingProxyType(
    {
        ".json": "nfnav JSON map",
        ".png": "Stage bitmap (needs a size or resolution)",
        ".pgm": "Stage bitmap (needs a size or resolution)",
        ".yaml": "ROS map_server YAML",
        ".yml": "ROS map_server YAML",
        ".map": "ARIA 2D-Map",
    }
)


def load_map_json(path: str | Path) -> Map:
    """Read and validate an nfnav JSON map file."""
    path = Path(path)
    if not path.is_file():
        raise MapFileNotFoundError(str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"cannot read the file ({exc})", source=str(path)) from exc
    return map_from_dict(parse_json_text(text, source=str(path)), source=str(path))


def parse_json_text(text: str, *, source: str = "") -> Any:
    """The parsed JSON document; anything that is not JSON raises :class:`MapFormatError`.

    Besides syntax errors that covers what :func:`json.loads` refuses with other
    exceptions: nesting deeper than Python's recursion limit and integers longer than
    Python's digit limit (4300 digits).
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapFormatError(
            f"line {exc.lineno} column {exc.colno}: not valid JSON ({exc.msg})", source=source
        ) from None
    except RecursionError:
        raise MapFormatError(
            "(document): arrays or objects are nested too deeply to read; a map nests at "
            "most four levels (obstacles[i].points[j])",
            source=source,
        ) from None
    except ValueError as exc:  # int() digit limit: a number literal of thousands of digits
        raise MapFormatError(
            f"(document): a number is too long to read ({exc}); write it with fewer digits",
            source=source,
        ) from None


def save_map_json(m: Map, path: str | Path) -> None:
    """Validate the map and write it as an nfnav JSON file (so every saved file loads).

    The file is replaced atomically (:func:`core.atomic.write_atomic`): a crash mid-save
    leaves the previous version, never a half-written file.
    """
    problems = validate_map(m)
    if problems:
        raise MapFormatError(problems, source=f"map {shown(m.name)} (not saved)")
    write_atomic(path, dumps_map(m))


def load_map(
    path: str | Path,
    *,
    size_m: tuple[float, float] | None = None,
    resolution_m: float | None = None,
    name: str | None = None,
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> Map:
    """Read any supported map file, chosen by suffix (see the module docstring).

    ``size_m`` (width, height in metres) or ``resolution_m`` (metres per pixel) scale a
    bitmap and are refused for other formats, which carry their own scale. ``name`` replaces
    the map's name (importers default to the file's stem). ``max_pixels`` caps the width x
    height of an image (a bitmap, or a ROS map's); it is checked before decoding.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        listing = ", ".join(f"{k} ({v})" for k, v in SUPPORTED_SUFFIXES.items())
        raise MapFormatError(
            f"unknown map format {path.suffix or '(no suffix)'!r}; supported: {listing}",
            source=str(path),
        )
    if not path.is_file():
        raise MapFileNotFoundError(str(path))
    is_bitmap = suffix in (".png", ".pgm")
    if not is_bitmap and (size_m is not None or resolution_m is not None):
        raise MapFormatError(
            f"--size/--resolution only apply to bitmaps (.png, .pgm); a {suffix} map "
            "carries its own scale, so drop them",
            source=str(path),
        )
    if is_bitmap:
        return import_stage_bitmap(
            path, size_m=size_m, resolution_m=resolution_m, name=name, max_pixels=max_pixels
        )
    if suffix in (".yaml", ".yml"):
        return import_ros_map(path, name=name, max_pixels=max_pixels)
    if suffix == ".map":
        return import_aria_map(path, name=name)
    m = load_map_json(path)
    return m if name is None else replace(m, name=name)
