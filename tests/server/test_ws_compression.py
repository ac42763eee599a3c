"""The websocket's permessage-deflate is off unless asked for, and on when it is.

Served by the real uvicorn (as ``nfnav serve`` does, :func:`server.app.uvicorn_config`) and
met by a ``websockets`` client, which offers the extension as a browser does.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from server.app import create_app, uvicorn_config
from server.process import set_mmap_threshold
from server.settings import SettingsError, load_settings
from server.ws import PROTOCOL
from tests.server.conftest import TOKEN


@contextmanager
def served(tmp_path: Path, **flags: object) -> Iterator[str]:
    import uvicorn

    settings = load_settings({"token": TOKEN, "maps_dir": str(tmp_path), **flags}, {})
    server = uvicorn.Server(uvicorn_config(create_app(settings), settings, port=0))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60.0
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "the server did not start"
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        yield f"ws://127.0.0.1:{port}/ws"
    finally:
        server.should_exit = True
        thread.join(timeout=30.0)


def negotiated_extensions(url: str) -> str | None:
    import websockets

    async def connect() -> str | None:
        async with websockets.connect(url, subprotocols=[PROTOCOL]) as ws:  # type: ignore[list-item]
            first = await asyncio.wait_for(ws.recv(), timeout=30.0)
            assert '"snapshot"' in str(first)
            return ws.response.headers.get("Sec-WebSocket-Extensions")

    return asyncio.run(connect())


@pytest.mark.parametrize(("flag", "deflate"), [(None, False), ("on", True), ("off", False)])
def test_permessage_deflate_follows_the_setting(
    tmp_path: Path, flag: str | None, deflate: bool
) -> None:
    with served(tmp_path, ws_compression=flag) as url:
        extensions = negotiated_extensions(url)
    assert (extensions is not None and "permessage-deflate" in extensions) is deflate


def test_ws_compression_takes_on_or_off_from_the_environment_too() -> None:
    assert load_settings({}, {"NFNAV_WS_COMPRESSION": "on"}).ws_compression is True
    with pytest.raises(SettingsError, match="ws_compression 'maybe': give on or off"):
        load_settings({"ws_compression": "maybe"}, {})


def test_the_mmap_threshold_is_fixed_on_glibc() -> None:
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("mallopt is glibc's")
    assert set_mmap_threshold(128 * 1024) is True
