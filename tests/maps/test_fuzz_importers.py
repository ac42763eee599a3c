"""Hostile files through every importer: only MapFormatError, saying where, never a crash.

Two layers. Property tests (hypothesis, derandomised so every run tries the same inputs)
feed random bytes and structure-aware mutations of valid files (:mod:`core.bench.fuzz_inputs`)
to :func:`core.maps.load_map`; the outcome is judged by the fuzz bench's own check
(:func:`core.bench.fuzz_bench.check_import`): a usable map, or a ``MapFormatError`` whose
every problem reads ``where: what``. Then one regression test per bug the fuzzing found,
each on the smallest file that showed it.
"""

from __future__ import annotations

import random
import struct
import tempfile
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from core.bench.fuzz_bench import check_import, map_problems
from core.bench.fuzz_inputs import IMPORTERS, FileCase, importer_case, png_image
from core.maps import (
    Bounds,
    Map,
    MapFormatError,
    import_aria_map,
    import_ros_map,
    import_stage_bitmap,
    load_map,
    load_map_json,
    map_from_dict,
    merge_rectangles,
    parse_aria_map,
    rectangle,
    validate_map,
)
from core.maps.imageio import DEFAULT_MAX_PIXELS, read_image_u8
from core.maps.raster import merge_cells

FUZZ = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow],
)
FUZZ_MORE = settings(FUZZ, max_examples=400)  # the structure-aware inputs: the real work


def _judge(case: FileCase) -> tuple[str, str]:
    with tempfile.TemporaryDirectory() as folder:
        return check_import(case, Path(folder))


@pytest.mark.parametrize("target", IMPORTERS)
@FUZZ_MORE
@given(rng=st.randoms(use_true_random=False))
def test_generated_and_mutated_files_never_crash_an_importer(
    target: str, rng: random.Random
) -> None:
    case = importer_case(target, rng)
    outcome, detail = _judge(case)
    assert outcome != "crash", f"{case.kind} {case.entry}: {detail}"


_SUFFIX = {"json": ".json", "png": ".png", "pgm": ".pgm", "map": ".map"}


@pytest.mark.parametrize("suffix", sorted(_SUFFIX.values()))
@FUZZ
@given(data=st.binary(max_size=4096))
def test_random_bytes_are_refused_with_a_map_format_error(suffix: str, data: bytes) -> None:
    options = {"resolution_m": 0.05} if suffix in (".png", ".pgm") else {}
    outcome, detail = _judge(FileCase({"f" + suffix: data}, "f" + suffix, "random", options))
    assert outcome != "crash", detail


@FUZZ
@given(yaml_bytes=st.binary(max_size=2048), image=st.binary(max_size=512))
def test_random_ros_yaml_and_image_bytes_are_refused(yaml_bytes: bytes, image: bytes) -> None:
    case = FileCase({"m.yaml": yaml_bytes, "m.pgm": image}, "m.yaml", "random")
    outcome, detail = _judge(case)
    assert outcome != "crash", detail


@FUZZ
@given(
    st.lists(st.tuples(st.integers(0, 30), st.integers(0, 30)), max_size=120),
)
def test_sparse_merge_gives_the_rectangles_of_the_raster(cells: list[tuple[int, int]]) -> None:
    grid = np.zeros((31, 31), dtype=np.bool_)
    for r, c in cells:
        grid[r, c] = True
    rows = np.array([r for r, _ in cells], dtype=np.int64)
    cols = np.array([c for _, c in cells], dtype=np.int64)
    assert merge_cells(rows, cols) == merge_rectangles(grid)


# ----------------------------------------------------------------------------- JSON


def _refused(path: Path, *words: str, **options: object) -> MapFormatError:
    """The importer's error for ``path``, checked to carry ``words`` and to say where."""
    with pytest.raises(MapFormatError) as info:
        load_map(path, **options)  # type: ignore[arg-type]
    message = str(info.value)
    for word in words:
        assert word in message, message
    assert all(":" in p and len(p) < 600 for p in info.value.problems), message
    return info.value


def test_json_nested_deeper_than_the_recursion_limit_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)  # was RecursionError
    _refused(path, "(document)", "nested too deeply")


def test_json_number_of_thousands_of_digits_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "long.json"
    path.write_text('{"version": ' + "9" * 5000 + "}")  # was ValueError (int digit limit)
    _refused(path, "number is too long")


def test_json_coordinates_beyond_the_limit_are_reported_not_overflowed(tmp_path: Path) -> None:
    # numpy overflowed (RuntimeWarning, an error under the test suite) in the
    # self-intersection test of a polygon with 1e300 coordinates.
    doc = {
        "format": "nfnav-map",
        "version": 1,
        "name": "far",
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 10},
        "obstacles": [
            {"type": "polygon", "points": [[1e300, 0]] + [[i, i * i] for i in range(1, 30)]}
        ],
    }
    with pytest.raises(MapFormatError, match=r"obstacles\[0\]\.points\[0\]\.x: 1e\+300 is beyond"):
        map_from_dict(doc)


def test_json_error_messages_stay_short_whatever_the_file_holds(tmp_path: Path) -> None:
    doc = {
        "format": "nfnav-map",
        "version": 1,
        "name": ["x" * 10_000] * 1000,
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 10},
        "starts": [{"name": "s" * 5000, "x": 1, "y": 1}],
        "scenarios": [{"start": "t" * 5000, "goal": "g"}],
        "k" * 10_000: 1,
    }
    with pytest.raises(MapFormatError) as info:
        map_from_dict(doc)
    assert all(len(p) < 600 for p in info.value.problems)
    assert any(p.startswith("name: must be a string") for p in info.value.problems)


# ----------------------------------------------------------------------------- bitmaps


def _png_with_size(width: int, height: int) -> bytes:
    """A small real PNG whose header claims ``width`` x ``height`` (CRC recomputed)."""
    data = bytearray(png_image(random.Random(1)))
    ihdr = bytearray(data[16:29])
    ihdr[0:8] = struct.pack(">II", width, height)
    data[16:29] = ihdr
    data[29:33] = struct.pack(">I", zlib.crc32(b"IHDR" + bytes(ihdr)) & 0xFFFFFFFF)
    return bytes(data)


def test_a_bitmap_too_large_for_memory_is_refused_before_decoding(tmp_path: Path) -> None:
    path = tmp_path / "bomb.png"
    path.write_bytes(_png_with_size(60_000, 60_000))  # ~900 bytes claiming 3.6 Gpx
    # The importer's cap refuses it (Pillow's own check, which raised DecompressionBombError,
    # a crash, once, no longer decides).
    _refused(path, "image:", "60000 x 60000 = 3600000000 pixels", "limit of 100000000")
    # 64 Mpx, under Pillow's limit: the importer's own cap refuses it, from the header.
    path.write_bytes(_png_with_size(8_000, 8_000))
    words = ("image:", "8000 x 8000 = 64000000 pixels", "limit of 50000000")
    _refused(path, *words, size_m=(5, 5), max_pixels=50_000_000)


def test_pillows_own_limit_does_not_decide(tmp_path: Path) -> None:
    """Between Pillow's limit (Image.MAX_IMAGE_PIXELS, ~89.5 Mpx: a DecompressionBombWarning,
    an error under this suite's filterwarnings) and the importers' cap (100 Mpx), an image
    loads; above the cap it is refused with the cap's message, also past twice Pillow's
    limit (where Pillow itself raises DecompressionBombError)."""
    pillow_limit = Image.MAX_IMAGE_PIXELS
    assert pillow_limit is not None and pillow_limit < 95_000_000 < DEFAULT_MAX_PIXELS
    path = tmp_path / "large.png"
    big = Image.new("1", (10_000, 9_500), 1)  # 95 Mpx, 1 bit per pixel: small on disk
    big.paste(0, (100, 200, 300, 400))
    big.save(path)
    del big
    data = read_image_u8(path)
    assert data.shape == (9_500, 10_000, 1) and data.dtype == np.uint8
    assert data[300, 200, 0] == 0 and data[0, 0, 0] == 255 and data[9_499, 9_999, 0] == 255
    del data
    with pytest.raises(MapFormatError, match="10000 x 9500 = 95000000 pixels is more than"):
        read_image_u8(path, max_pixels=90_000_000)
    # 200 Mpx declared, more than twice Pillow's limit: refused by the cap, in its words.
    path.write_bytes(_png_with_size(20_000, 10_000))
    words = ("20000 x 10000 = 200000000 pixels", "limit of 150000000")
    error = _refused(path, *words, resolution_m=0.05, max_pixels=150_000_000)
    assert "decompression" not in str(error)
    assert pillow_limit == Image.MAX_IMAGE_PIXELS  # the process-wide setting is untouched


def test_the_pixel_cap_is_a_parameter(tmp_path: Path) -> None:
    img = np.full((40, 50), 255, dtype=np.uint8)
    img[10:20, 10:20] = 0
    path = tmp_path / "plan.png"
    Image.fromarray(img, mode="L").save(path)
    _refused(path, "50 x 40 = 2000 pixels", "limit of 1999", resolution_m=0.1, max_pixels=1999)
    m = import_stage_bitmap(path, resolution_m=0.1, max_pixels=2000)
    assert len(m.obstacles) == 1 and map_problems(m) == []
    yaml_path = tmp_path / "plan.yaml"
    yaml_path.write_text("image: plan.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFormatError, match="limit of 1999"):
        import_ros_map(yaml_path, max_pixels=1999)
    with pytest.raises(ValueError, match="max_pixels must be a positive whole number"):
        load_map(path, resolution_m=0.1, max_pixels=0)


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"P1\n3 2\n0 1\n", "ValueError"),  # not enough image data (was ValueError)
        (b"P5\n3 x\n255\n" + bytes(6), "ValueError"),  # bad header number (was ValueError)
        (b"P5\n3 2\n0\n" + bytes(6), "ValueError"),  # maxval 0 (was ValueError)
        (b"P2\n2 1\n255\n7 300\n", "ValueError"),  # value above maxval (was ValueError)
    ],
)
def test_corrupt_pgm_is_a_format_error(tmp_path: Path, data: bytes, reason: str) -> None:
    path = tmp_path / "bad.pgm"
    path.write_bytes(data)
    _refused(path, "image: cannot read the image", reason, resolution_m=0.05)


def test_truncated_png_chunk_is_a_format_error(tmp_path: Path) -> None:
    data = bytearray(png_image(random.Random(2)))
    body = b"\x00\x00"  # a pHYs chunk needs 9 bytes: Pillow raised ValueError
    chunk = struct.pack(">I", len(body)) + b"pHYs" + body
    chunk += struct.pack(">I", zlib.crc32(b"pHYs" + body) & 0xFFFFFFFF)
    path = tmp_path / "bad.png"
    path.write_bytes(bytes(data[:33]) + chunk + bytes(data[33:]))
    _refused(path, "image: cannot read the image", resolution_m=0.05)


def test_sixteen_bit_images_are_refused_naming_the_mode(tmp_path: Path) -> None:
    path = tmp_path / "deep.pgm"
    path.write_bytes(b"P5\n2 1\n65535\n" + bytes(4))
    _refused(path, "image: mode", "not supported", resolution_m=0.05)


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"resolution_m": 1e300}, ("scale:", "beyond")),  # coordinates overflowed to inf
        ({"resolution_m": 5e-324}, ("scale:", "less than")),  # zero-size pixels
        ({"size_m": (1e308, 1.0)}, ("scale:", "beyond")),
    ],
)
def test_stage_scales_that_cannot_be_represented_are_refused(
    tmp_path: Path, options: dict[str, object], words: tuple[str, ...]
) -> None:
    img = np.full((8, 8), 0, dtype=np.uint8)
    img[::2, ::2] = 255  # a checkerboard: many rectangles
    path = tmp_path / "plan.pgm"
    Image.fromarray(img, mode="L").save(path)
    _refused(path, *words, **options)


# ----------------------------------------------------------------------------- ROS


def _ros(tmp_path: Path, yaml_text: str | bytes) -> Path:
    img = np.full((4, 4), 254, dtype=np.uint8)
    img[1, 1] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "floor.pgm")
    path = tmp_path / "floor.yaml"
    if isinstance(yaml_text, bytes):
        path.write_bytes(yaml_text)
    else:
        path.write_text(yaml_text)
    return path


_BASE = "image: floor.pgm\nresolution: 0.5\n"


@pytest.mark.parametrize(
    ("yaml_text", "words"),
    [
        (b"image: \xff\xfe\n", ("byte 7", "not UTF-8")),  # was UnicodeDecodeError
        ("a: " + "[" * 5000, ("not valid YAML",)),  # was RecursionError, after seconds
        ("a: 2001-02-30\n" + _BASE, ("(document)", "day is out of range")),  # was ValueError
        (_BASE + "origin: [" + "9" * 5000 + ", 0, 0]\n", ("not valid YAML",)),  # ValueError
        ("image: floor.pgm\nresolution: " + "9" * 400 + "\norigin: [0, 0, 0]\n", ("resolution:",)),
        (_BASE + "origin: [0, 0, .nan]\n", ("origin:", "three finite numbers")),  # cos(nan)
        (_BASE + "origin: [.inf, 0, 0]\n", ("origin:",)),  # bounds of inf, unsaveable map
        (_BASE + "origin: [1.0e+12, 0, 0]\n", ("origin:", "beyond")),
        ("image: floor.pgm\nresolution: 1.0e+300\norigin: [0, 0, 0]\n", ("resolution:", "beyond")),
        ("image: floor.pgm\nresolution: 1.0e-300\norigin: [0, 0, 0]\n", ("resolution:", "below")),
        ("image: " + "a" * 5000 + ".pgm\nresolution: 1\norigin: [0, 0, 0]\n", ("image:",)),
        (_BASE + "origin: [0, 0, 0]\n1: one\nextra: 2\n", ()),  # mixed keys: sorted() failed
    ],
)
def test_ros_metadata_bugs_found_by_fuzzing(
    tmp_path: Path, yaml_text: str | bytes, words: tuple[str, ...]
) -> None:
    path = _ros(tmp_path, yaml_text)
    if not words:
        m = import_ros_map(path)
        assert m.extras["ignored_keys"] == ["1", "extra"] and map_problems(m) == []
        return
    _refused(path, *words)


def test_ros_billion_laughs_makes_a_short_message(tmp_path: Path) -> None:
    # repr() of this origin has 9**8 elements: building the message never finished.
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 8)]
    path = _ros(tmp_path, "\n".join(lines) + "\n" + _BASE + "origin: *a7\n")
    error = _refused(path, "origin: must be [x, y, yaw]")
    assert len(str(error)) < 600


# ----------------------------------------------------------------------------- ARIA


def test_aria_points_far_apart_need_no_giant_raster() -> None:
    # Two points 1 000 km apart on a 20 mm lattice: the dense raster had 2.5e15 cells
    # (MemoryError, or minutes of swapping on the way to it).
    text = "2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nDATA\n0 0\n1e9 1e9\n20 0\n"
    m = parse_aria_map(text, name="far")
    assert m.extras["point_rectangles"] == 2 and map_problems(m) == []


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("Resolution: 1e-300", ("Resolution:", "below")),  # zero-size cells
        ("Resolution: 1e300", ("Resolution:", "beyond")),  # cells at 1e296 m
        ("LINES\n1e300 0 -1e300 1", ("line 5:", "beyond")),  # rotation overflowed to inf
        ("DATA\n1e300 1", ("line 5:", "beyond")),
        ('Cairn: Goal 1e300 0 0 "" ICON "g"', ("line 4:", "beyond")),
        ('Cairn: Sim.BoxObstacle 0 0 1e308 "" ICON "" -1e308 0 1e308 1', ("line 4:", "beyond")),
    ],
)
def test_aria_values_that_cannot_be_represented_are_refused(
    line: str, words: tuple[str, ...]
) -> None:
    text = f"2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\n{line}\nDATA\n10 10\n"
    with pytest.raises(MapFormatError) as info:
        parse_aria_map(text, name="bad", source="bad.map")
    for word in words:
        assert word in str(info.value)


def test_aria_cairns_without_extent_are_skipped() -> None:
    text = (
        "2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\n"
        'Cairn: ForbiddenLine 0 0 0 "" ICON "" 5 5 5 5\n'  # zero length
        'Cairn: Sim.BoxObstacle 100 100 30 "" ICON "" 10 10 10.000000000000002 20\n'  # 1 ulp
        'Cairn: Sim.BoxObstacle 100 100 30 "" ICON "" 10 10 60 20\n'
    )
    m = parse_aria_map(text, name="boxes")
    assert [o.id for o in m.obstacles] == ["box_6"]
    assert m.extras["degenerate_cairns_skipped"] == 2 and map_problems(m) == []


def test_aria_line_numbers_count_every_line_break_as_editors_do() -> None:
    # splitlines() also split at \x0b, \x1c, \u2028 ...: the reported line was off.
    text = "2D-Map\nMinPos: 0 0\x0b\nMaxPos: 1 1\r\nLINES\rbad line\n"
    with pytest.raises(MapFormatError, match="line 5: expected 4 numbers"):
        parse_aria_map(text, name="bad")


def test_aria_and_json_files_import_from_disk(tmp_path: Path) -> None:
    """The file entry points behave like the text ones (same errors, same maps)."""
    aria = tmp_path / "a.map"
    aria.write_bytes(b"2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\nDATA\n10 10\n")
    assert len(import_aria_map(aria).obstacles) == 1
    js = tmp_path / "j.json"
    js.write_bytes(b"\xff")
    with pytest.raises(MapFormatError, match="cannot read the file"):
        load_map_json(js)


@pytest.mark.parametrize("kind", ["polygon", "polyline"])
def test_json_obstacle_without_points_is_reported(kind: str) -> None:
    # The obstacle boxes of the start/goal check took min() of no points (ValueError).
    doc = {
        "format": "nfnav-map",
        "version": 1,
        "name": "empty",
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 10},
        "obstacles": [{"type": kind, "points": []}],
        "starts": [{"name": "s", "x": 1, "y": 1}],
    }
    with pytest.raises(MapFormatError, match=r"obstacles\[0\]\.points: a \w+ needs at least"):
        map_from_dict(doc)


def test_json_keys_that_are_blank_or_invisible_are_shown_quoted() -> None:
    doc = {
        "format": "nfnav-map",
        "version": 1,
        "name": "keys",
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 10},
        "\u2028": 1,  # the message started with an invisible character
    }
    with pytest.raises(MapFormatError, match=r"^\['\\u2028'\]: unknown field"):
        map_from_dict(doc)


def test_small_cells_far_from_the_origin_are_not_zero_area() -> None:
    # The shoelace on absolute coordinates gave exactly 0 for 76 of these 200 5-cm cells at
    # UTM-size coordinates (a false "zero area" problem).
    cells = tuple(
        rectangle(5e6 + 10.05 + i * 0.013, 5e6 + 20.05, 5e6 + 10.1 + i * 0.013, 5e6 + 20.1)
        for i in range(200)
    )
    m = Map("utm", Bounds(5e6, 5e6, 5e6 + 100, 5e6 + 100), cells)
    assert validate_map(m) == []
