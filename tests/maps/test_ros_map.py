"""ROS map_server maps: YAML metadata + PGM, generated here with known geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.maps import Map, MapFormatError, import_ros_map, load_map, validate_map

RES_M = 0.5
ORIGIN = (-1.0, 2.0)


def _image() -> np.ndarray:
    """4 rows x 6 columns; row 0 is the top of the map."""
    img = np.full((4, 6), 254, dtype=np.uint8)  # free
    img[0:2, 4:6] = 0  # occupied 2x2 block, top-right
    img[3, 0] = 89  # p = 166/255 = 0.651 > 0.65: occupied, bottom-left
    img[3, 2] = 90  # p = 0.647: not occupied (unknown)
    img[1, 1] = 205  # p = 0.196...: unknown
    return img


def _write(tmp_path: Path, yaml_text: str, img: np.ndarray | None = None) -> Path:
    Image.fromarray(_image() if img is None else img, mode="L").save(tmp_path / "floor.pgm")
    path = tmp_path / "floor.yaml"
    path.write_text(yaml_text)
    return path


YAML = (
    "image: floor.pgm\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\n"
    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def _boxes(m: Map) -> list[tuple[float, float, float, float]]:
    out = []
    for o in m.obstacles:
        xs, ys = [p[0] for p in o.points], [p[1] for p in o.points]
        out.append((min(xs), min(ys), max(xs), max(ys)))
    return sorted(out)


def test_origin_is_the_lower_left_corner_and_rows_flip(tmp_path: Path) -> None:
    m = load_map(_write(tmp_path, YAML))
    assert m.name == "floor" and not m.boundary_walls
    ox, oy = ORIGIN
    assert (m.bounds.xmin_m, m.bounds.ymin_m) == (ox, oy)
    assert (m.bounds.xmax_m, m.bounds.ymax_m) == (ox + 6 * RES_M, oy + 4 * RES_M)
    # The block in image rows 0-1 (top) lies at the top of the map: y in [3, 4].
    # The bottom-left pixel (row 3, column 0) starts exactly at the origin.
    assert _boxes(m) == [(-1.0, 2.0, -0.5, 2.5), (1.0, 3.0, 2.0, 4.0)]
    assert m.extras["unknown_cells"] == 2  # unknown cells are not obstacles
    assert validate_map(m) == []


def test_negate_inverts_the_occupancy(tmp_path: Path) -> None:
    img = np.full((2, 2), 0, dtype=np.uint8)
    img[0, 1] = 255  # with negate, white is occupied
    m = import_ros_map(_write(tmp_path, YAML.replace("negate: 0", "negate: 1"), img))
    assert _boxes(m) == [(-0.5, 2.5, 0.0, 3.0)]


def test_threshold_defaults_and_colour_images(tmp_path: Path) -> None:
    rgb = np.full((2, 2, 3), 255, dtype=np.uint8)
    rgb[1, 0] = (0, 0, 255)  # mean 85: p = 0.667 > 0.65, occupied
    rgb[0, 0] = (255, 0, 255)  # mean 170: p = 0.333, unknown
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "c.png")
    path = tmp_path / "c.yml"
    path.write_text("image: c.png\nresolution: 1\norigin: [0, 0, 0]\n")
    m = load_map(path)
    assert _boxes(m) == [(0.0, 0.0, 1.0, 1.0)] and m.extras["unknown_cells"] == 1


def test_a_rotated_origin_rotates_the_map(tmp_path: Path) -> None:
    m = import_ros_map(_write(tmp_path, YAML.replace("0.0]", f"{math.pi / 2}]")))
    # Local (x, y) -> origin + (-y, x): the 6 x 4 px image now spans 2 m in x, 3 m in y.
    assert (m.bounds.xmin_m, m.bounds.xmax_m) == pytest.approx((-3.0, -1.0))
    assert (m.bounds.ymin_m, m.bounds.ymax_m) == pytest.approx((2.0, 5.0))
    boxes = _boxes(m)
    assert boxes[0] == pytest.approx((-3.0, 4.0, -2.0, 5.0))  # the 2x2 block
    assert boxes[1] == pytest.approx((-1.5, 2.0, -1.0, 2.5))  # the origin pixel


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        ("- just\n- a list\n", "must be a YAML mapping"),
        ("image: floor.pgm\norigin: [0, 0, 0]\n", "resolution: required field is missing"),
        ("image: floor.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution: must be > 0"),
        ("image: floor.pgm\nresolution: 1\norigin: [0, 0]\n", r"origin: must be \[x, y, yaw\]"),
        ("image: floor.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 2\n", "negate: must be 0"),
        ("image: floor.pgm\nresolution: 1\norigin: [0, 0, 0]\nmode: raw\n", "mode: 'raw' is not"),
        ("resolution: 1\norigin: [0, 0, 0]\n", "image: must be the image file name"),
        ("image: gone.pgm\nresolution: 1\norigin: [0, 0, 0]\n", "map file not found.*gone.pgm"),
        (
            "image: floor.pgm\nresolution: 1\norigin: [0, 0, 0]\nfree_thresh: 0.9\n",
            "need 0 <= free_thresh <= occupied_thresh <= 1",
        ),
        ("image: [oops\n", "not valid YAML"),
    ],
)
def test_bad_metadata_is_explained(tmp_path: Path, yaml_text: str, message: str) -> None:
    with pytest.raises(MapFormatError, match=message):
        import_ros_map(_write(tmp_path, yaml_text))
