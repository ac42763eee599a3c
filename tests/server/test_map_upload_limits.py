"""Hostile uploads to /api/maps/{name}/import are refused with 422 naming the problem."""

from __future__ import annotations

import random
import struct
import zlib
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.bench.fuzz_inputs import png_image
from server.errors import InvalidInputError
from server.maps_store import MapStore
from tests.server.conftest import AUTH


def _png_claiming(width: int, height: int) -> bytes:
    data = bytearray(png_image(random.Random(3)))
    ihdr = bytearray(data[16:29])
    ihdr[0:8] = struct.pack(">II", width, height)
    data[16:29] = ihdr
    data[29:33] = struct.pack(">I", zlib.crc32(b"IHDR" + bytes(ihdr)) & 0xFFFFFFFF)
    return bytes(data)


@pytest.mark.parametrize(
    ("query", "body", "words"),
    [
        ("format=.png&resolution_m=0.05", _png_claiming(60_000, 60_000), "image:"),
        ("format=.png&size_m=1e308x1", png_image(random.Random(4)), "scale:"),
        ("format=.json", b"[" * 100_000, "nested too deeply"),
        ("format=.map", b"2D-Map\nMinPos: 0 0\nMaxPos: 1 1\nDATA\n1e300 0\n", "line 5"),
    ],
)
def test_hostile_uploads_are_refused(
    client: TestClient, query: str, body: bytes, words: str
) -> None:
    r = client.post(f"/api/maps/up/import?{query}", content=body, headers=AUTH)
    assert r.status_code == 422, r.text
    assert words in r.json()["detail"]
    assert client.get("/api/maps/up").status_code == 404  # nothing was stored


def test_the_store_takes_its_pixel_cap(tmp_path: Path) -> None:
    small = MapStore(tmp_path / "builtin", tmp_path / "maps", max_pixels=10)
    image = png_image(random.Random(5))
    with pytest.raises(InvalidInputError, match="limit of 10 pixels"):
        small.parse_upload(image, ".png", "tiny", None, 0.05)
    roomy = MapStore(tmp_path / "builtin", tmp_path / "maps")
    m = roomy.parse_upload(image, ".png", "tiny", None, 0.05)
    assert m.name == "tiny"
