"""``load_map``: one entry point that picks the reader by suffix and explains misuse."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.maps import (
    SUPPORTED_SUFFIXES,
    MapFileNotFoundError,
    MapFormatError,
    load_map,
    map_to_dict,
    save_map_json,
)
from tests.maps.test_jsonfmt import example_doc


def test_json_by_suffix_and_renaming(tmp_path: Path) -> None:
    path = tmp_path / "world.json"
    path.write_text(json.dumps(example_doc()))
    m = load_map(path)
    assert m.name == "sampler" and len(m.obstacles) == 4
    renamed = load_map(path, name="other")
    assert renamed.name == "other" and renamed.obstacles == m.obstacles


def test_an_imported_bitmap_saves_as_json_and_loads_back(tmp_path: Path) -> None:
    img = np.full((8, 8), 255, dtype=np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0  # a frame
    img[3:5, 3:5] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "frame.PNG")  # suffixes are case-blind
    m = load_map(tmp_path / "frame.PNG", size_m=(4.0, 4.0))
    save_map_json(m, tmp_path / "frame.json")
    back = load_map(tmp_path / "frame.json")
    assert back == m and map_to_dict(back) == map_to_dict(m)


def test_unknown_suffix_lists_the_formats(tmp_path: Path) -> None:
    path = tmp_path / "world.svg"
    path.write_text("<svg/>")
    with pytest.raises(
        MapFormatError, match=r"unknown map format '\.svg'; supported: \.json"
    ) as info:
        load_map(path)
    assert all(suffix in str(info.value) for suffix in SUPPORTED_SUFFIXES)


def test_missing_file_is_clear(tmp_path: Path) -> None:
    with pytest.raises(MapFileNotFoundError, match=r"map file not found: .*nowhere\.png"):
        load_map(tmp_path / "nowhere.png", size_m=(1, 1))


def test_scales_are_refused_where_the_format_has_its_own(tmp_path: Path) -> None:
    path = tmp_path / "world.json"
    path.write_text(json.dumps(example_doc()))
    with pytest.raises(MapFormatError, match="only apply to bitmaps"):
        load_map(path, size_m=(10, 10))
    with pytest.raises(MapFormatError, match="only apply to bitmaps"):
        load_map(path, resolution_m=0.05)
