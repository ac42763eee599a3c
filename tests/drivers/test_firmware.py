"""The hub sketch: built with Debian's AVR toolchain when it is installed, and consistent
with the host's protocol module either way."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

import pytest

from core.drivers.hub import MAX_LINE_BYTES, PROTOCOL_VERSION

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


def _build_module() -> ModuleType:
    spec = importlib.util.spec_from_file_location("nfhub_build", FIRMWARE / "build.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_sketch_speaks_the_hosts_protocol_version() -> None:
    sketch = (FIRMWARE / "nfhub" / "nfhub.ino").read_text()
    assert re.search(rf"PROTOCOL_VERSION = {PROTOCOL_VERSION};", sketch)
    assert re.search(rf"MAX_LINE = {MAX_LINE_BYTES};", sketch)
    for kind in ("HELLO", "IMU", "RSSI", "STA", "ERR", "VER", "START", "STOP", "RATE"):
        assert f'"{kind}"' in sketch


def test_sketch_builds_and_fits_an_uno(tmp_path: Path) -> None:
    build = _build_module()
    missing = build.toolchain_missing()
    if missing:
        pytest.skip(f"no AVR toolchain: {missing}")
    program, data = build.build(tmp_path)
    assert (tmp_path / "nfhub.hex").read_text().startswith(":")
    assert 0 < program <= build.FLASH_BYTES
    assert 0 < data <= build.RAM_BYTES - 512  # leave room for the stack
