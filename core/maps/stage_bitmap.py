"""Import a Stage floor-plan bitmap (PNG, PGM, ...) the way Stage itself reads it.

Stage's rules, reproduced exactly:

- a pixel is an obstacle when its first channel (red, or grey) is <= 127;
- only the bounding box of the obstacle pixels counts, columns ``[x0, x1)`` and rows
  ``[y0, y1)``; it is stretched to the model size ``(sx, sy)`` metres, x and y independently;
- the world origin is the box centre, x to the right, y up (image rows run down), so the
  centre of pixel (column c, row r) lies at
  ``X = -sx/2 + (c - x0 + 0.5) * sx / (x1 - x0)``, ``Y = sy/2 - (r - y0 + 0.5) * sy / (y1 - y0)``;
- a wall surrounds the box (``boundary_walls`` true, bounds ``[-sx/2, sx/2] x [-sy/2, sy/2]``).

Instead of a size one may give ``resolution_m`` (metres per pixel, both axes); the box then
measures ``(x1 - x0) * resolution_m`` by ``(y1 - y0) * resolution_m``. Obstacle pixels become a
few axis-aligned rectangles (:func:`core.maps.raster.merge_rectangles`). A bitmap carries no
starts or goals: the map has none, callers add them.

A scale is refused when a pixel would measure less than
:data:`~core.maps.validate.MIN_CELL_M` or the map would reach beyond
:data:`~core.maps.validate.COORDINATE_LIMIT_M`; an image that declares more than
``max_pixels`` pixels is refused before it is decoded (:mod:`core.maps.imageio`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core.maps.errors import MapFormatError
from core.maps.imageio import DEFAULT_MAX_PIXELS, read_image_u8
from core.maps.model import Bounds, Map, rectangle
from core.maps.raster import merge_rectangles
from core.maps.validate import COORDINATE_LIMIT_M, MIN_CELL_M

__all__ = ["DARK_MAX", "import_stage_bitmap", "stage_map_from_dark"]

DARK_MAX = 127
"""A pixel whose first channel is at most this is an obstacle."""


def import_stage_bitmap(
    path: str | Path,
    *,
    size_m: tuple[float, float] | None = None,
    resolution_m: float | None = None,
    name: str | None = None,
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> Map:
    """Read a bitmap file into a :class:`Map`; exactly one of ``size_m``/``resolution_m``.

    ``max_pixels`` caps the image's width x height (checked before decoding)."""
    path = Path(path)
    pixels = read_image_u8(path, max_pixels=max_pixels)
    dark = pixels[:, :, 0] <= DARK_MAX
    return stage_map_from_dark(
        dark,
        size_m=size_m,
        resolution_m=resolution_m,
        name=path.stem if name is None else name,
        source_label=path.name,
    )


def stage_map_from_dark(
    dark: npt.NDArray[np.bool_],
    *,
    size_m: tuple[float, float] | None = None,
    resolution_m: float | None = None,
    name: str = "bitmap",
    source_label: str = "bitmap",
) -> Map:
    """The map of an obstacle mask ``dark[row, column]`` (row 0 at the top)."""
    if (size_m is None) == (resolution_m is None):
        raise MapFormatError(
            "a bitmap has no size in metres: pass --size WxH (metres, e.g. --size 16x16) "
            "or --resolution M (metres per pixel), exactly one of them; "
            "in Python size_m=(w, h) or resolution_m=m",
            source=source_label,
        )
    rows = np.flatnonzero(dark.any(axis=1))
    cols = np.flatnonzero(dark.any(axis=0))
    if rows.size == 0:
        raise MapFormatError(
            f"image: no obstacle pixels (first channel <= {DARK_MAX}); "
            "Stage sizes the map by its dark pixels, so an all-free image has no extent",
            source=source_label,
        )
    x0, x1 = int(cols[0]), int(cols[-1]) + 1
    y0, y1 = int(rows[0]), int(rows[-1]) + 1
    w_px, h_px = x1 - x0, y1 - y0
    if size_m is not None:
        sx, sy = float(size_m[0]), float(size_m[1])
        if not (math.isfinite(sx) and math.isfinite(sy) and sx > 0 and sy > 0):
            raise MapFormatError(
                f"size: must be two positive metres, got {size_m}", source=source_label
            )
    else:
        res = float(resolution_m) if resolution_m is not None else math.nan
        if not (math.isfinite(res) and res > 0):
            raise MapFormatError(
                f"resolution: must be positive metres per pixel, got {res}", source=source_label
            )
        sx, sy = w_px * res, h_px * res
    cell_x_m, cell_y_m = sx / w_px, sy / h_px
    if min(cell_x_m, cell_y_m) < MIN_CELL_M:
        raise MapFormatError(
            f"scale: a pixel would measure {min(cell_x_m, cell_y_m):g} m, less than "
            f"{MIN_CELL_M:g} m; give the size or resolution in metres",
            source=source_label,
        )
    if max(sx, sy) / 2 > COORDINATE_LIMIT_M:
        raise MapFormatError(
            f"scale: the map would measure {sx:g} x {sy:g} m, beyond +-{COORDINATE_LIMIT_M:g} m; "
            "give the size or resolution in metres",
            source=source_label,
        )

    def x_at(c: int) -> float:  # left edge of box column c (box-relative)
        return -sx / 2 + c * sx / w_px

    def y_at(r: int) -> float:  # top edge of box row r (box-relative)
        return sy / 2 - r * sy / h_px

    cells = merge_rectangles(dark[y0:y1, x0:x1])
    obstacles = tuple(rectangle(x_at(c0), y_at(r1), x_at(c1), y_at(r0)) for r0, r1, c0, c1 in cells)
    return Map(
        name=name,
        bounds=Bounds(-sx / 2, -sy / 2, sx / 2, sy / 2),
        obstacles=obstacles,
        boundary_walls=True,
        description=f"Stage bitmap {source_label}, {sx:g} x {sy:g} m",
        source=source_label,
        extras={
            "importer": "stage_bitmap",
            "image_px": (int(dark.shape[1]), int(dark.shape[0])),
            "dark_bbox_px": {"x0": x0, "x1": x1, "y0": y0, "y1": y1},
            "m_per_px": (sx / w_px, sy / h_px),
            "rectangles": len(obstacles),
        },
    )
