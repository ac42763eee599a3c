"""Stage bitmaps: Stage's own pixel-to-world rule on small generated images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.maps import Map, MapFormatError, import_stage_bitmap, load_map, validate_map

# 20 x 10 pixel image: two single dark pixels fix the dark bounding box to columns [2, 18)
# and rows [1, 9); a dark 4 x 3 block sits inside at columns 5..8, rows 3..5.
X0, X1, Y0, Y1 = 2, 18, 1, 9
BLOCK_COLS, BLOCK_ROWS = (5, 8), (3, 5)


def _grey(tmp_path: Path, name: str = "plan.png") -> Path:
    img = np.full((10, 20), 255, dtype=np.uint8)
    img[Y0, X0] = 0
    img[Y1 - 1, X1 - 1] = 127  # <= 127 is still an obstacle
    img[BLOCK_ROWS[0] : BLOCK_ROWS[1] + 1, BLOCK_COLS[0] : BLOCK_COLS[1] + 1] = 40
    img[0, 0] = 128  # just above the threshold: free, and outside the box
    path = tmp_path / name
    Image.fromarray(img, mode="L").save(path)
    return path


def _pixel_centre(c: int, r: int, sx: float, sy: float) -> tuple[float, float]:
    """The formula of the worlds README, written out independently of the importer."""
    return (
        -sx / 2 + (c - X0 + 0.5) * sx / (X1 - X0),
        sy / 2 - (r - Y0 + 0.5) * sy / (Y1 - Y0),
    )


def _box(m: Map, index: int) -> tuple[float, float, float, float]:
    xs = [p[0] for p in m.obstacles[index].points]
    ys = [p[1] for p in m.obstacles[index].points]
    return (min(xs), min(ys), max(xs), max(ys))


def test_block_corners_follow_the_stage_formula(tmp_path: Path) -> None:
    sx, sy = 8.0, 2.0  # 0.5 m/px in x, 0.25 m/px in y: the axes scale independently
    m = import_stage_bitmap(_grey(tmp_path), size_m=(sx, sy))
    assert m.bounds.xmin_m == -4.0 and m.bounds.xmax_m == 4.0
    assert m.bounds.ymin_m == -1.0 and m.bounds.ymax_m == 1.0
    assert m.boundary_walls and m.starts == () and m.goals == ()
    assert m.name == "plan" and m.extras["dark_bbox_px"] == {"x0": 2, "x1": 18, "y0": 1, "y1": 9}
    assert m.extras["m_per_px"] == (0.5, 0.25)
    assert len(m.obstacles) == 3  # the block merges into one rectangle
    (c0, c1), (r0, r1) = BLOCK_COLS, BLOCK_ROWS
    # Outer corners of the block = corner pixel centres -/+ half a pixel; y grows upwards.
    left, top = _pixel_centre(c0, r0, sx, sy)
    right, bottom = _pixel_centre(c1, r1, sx, sy)
    expected = (left - 0.25, bottom - 0.125, right + 0.25, top + 0.125)
    assert _box(m, 1) == pytest.approx(expected, abs=1e-12)
    assert expected == (-2.5, -0.25, -0.5, 0.5)
    # The two bbox-defining pixels sit in the top-left and bottom-right corners of the box.
    assert _box(m, 0) == pytest.approx((-4.0, 0.75, -3.5, 1.0), abs=1e-12)
    assert _box(m, 2) == pytest.approx((3.5, -1.0, 4.0, -0.75), abs=1e-12)
    assert validate_map(m) == []


def test_resolution_instead_of_size(tmp_path: Path) -> None:
    m = import_stage_bitmap(_grey(tmp_path), resolution_m=0.1)
    # 16 x 8 dark-box pixels at 0.1 m.
    assert (m.bounds.xmin_m, m.bounds.xmax_m) == pytest.approx((-0.8, 0.8))
    assert (m.bounds.ymin_m, m.bounds.ymax_m) == pytest.approx((-0.4, 0.4))
    assert _box(m, 1) == pytest.approx((-0.5, -0.1, -0.1, 0.2), abs=1e-12)


def test_pgm_and_colour_images_use_the_first_channel(tmp_path: Path) -> None:
    pgm = tmp_path / "plan.pgm"
    Image.open(_grey(tmp_path)).save(pgm)
    from_pgm = load_map(pgm, size_m=(8, 2))
    assert from_pgm.obstacles == import_stage_bitmap(_grey(tmp_path), size_m=(8, 2)).obstacles
    rgb = np.full((4, 4, 3), 255, dtype=np.uint8)
    rgb[0, 0] = (100, 255, 255)  # dark red channel: obstacle, whatever green and blue say
    rgb[3, 3] = (0, 0, 0)
    rgb[1, 1] = (200, 0, 0)  # bright red channel: free
    path = tmp_path / "colour.png"
    Image.fromarray(rgb, mode="RGB").save(path)
    m = import_stage_bitmap(path, size_m=(4, 4), name="colour map")
    assert m.name == "colour map" and len(m.obstacles) == 2


def test_a_bitmap_needs_exactly_one_scale(tmp_path: Path) -> None:
    path = _grey(tmp_path)
    with pytest.raises(MapFormatError, match=r"pass --size WxH \(metres") as info:
        load_map(path)
    assert "--resolution M" in str(info.value) and "plan.png" in str(info.value)
    with pytest.raises(MapFormatError, match="exactly one"):
        import_stage_bitmap(path, size_m=(8, 2), resolution_m=0.1)
    with pytest.raises(MapFormatError, match="size: must be two positive metres"):
        import_stage_bitmap(path, size_m=(8, -2))
    with pytest.raises(MapFormatError, match="resolution: must be positive"):
        import_stage_bitmap(path, resolution_m=0.0)


def test_unreadable_and_empty_images(tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    Image.new("L", (5, 5), 255).save(blank)
    with pytest.raises(MapFormatError, match="no obstacle pixels"):
        import_stage_bitmap(blank, size_m=(1, 1))
    fake = tmp_path / "fake.png"
    fake.write_text("not an image")
    with pytest.raises(MapFormatError, match="cannot read the image"):
        import_stage_bitmap(fake, size_m=(1, 1))
    deep = tmp_path / "deep.png"
    Image.fromarray(np.zeros((3, 3), dtype=np.uint16)).save(deep)
    with pytest.raises(MapFormatError, match="not supported"):
        import_stage_bitmap(deep, size_m=(1, 1))
