"""The /view3d websocket bridge closes quietly when the browser (or viser) goes away.

A real uvicorn server in a thread (the same websocket implementation ``nfnav serve`` uses)
with a real viser server behind the proxy; the browser is a websockets client that drops its
TCP connection without a closing handshake, as a closed tab or a killed test browser does.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import uvicorn
import viser
from fastapi import FastAPI
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.app import create_app
from server.settings import load_settings
from tests.server.conftest import TOKEN

_PROXY_LOGGER = "server.view3d_proxy"


def _until(pred: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


@contextmanager
def _serving(tmp_path: Path) -> Iterator[tuple[int, FastAPI]]:
    """The console app (with its 3D view) on a free loopback port, run by uvicorn."""
    settings = load_settings(
        {"token": TOKEN, "speed": "max", "maps_dir": str(tmp_path), "viser": "on", "viser_port": 0},
        {},
    )
    app = create_app(settings)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    # log_config=None: uvicorn keeps the logging set-up of the process, so its records
    # (such as "Exception in ASGI application") reach pytest's caplog.
    config = uvicorn.Config(app, log_config=None, ws="websockets-sansio", lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        assert _until(lambda: server.started), "uvicorn did not start"
        yield port, app
    finally:
        server.should_exit = True
        thread.join(timeout=20.0)
        sock.close()
    assert not thread.is_alive(), "uvicorn did not stop"


def _errors(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [
        f"{r.name}: {r.getMessage()}"
        for r in caplog.records
        if r.levelno >= logging.ERROR or r.exc_info is not None
    ]


def test_a_browser_that_vanishes_mid_stream_leaves_no_traceback(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # (One level only: each set_level also sets the capturing handler's level.) uvicorn's
    # ERROR records pass whatever its logger's level.
    caplog.set_level(logging.DEBUG, logger=_PROXY_LOGGER)
    protocol = f"viser-v{viser.__version__}"
    with _serving(tmp_path) as (port, _app):
        for attempt in range(3):  # several tabs, each dropped without a closing handshake
            ws = connect(f"ws://127.0.0.1:{port}/view3d", subprotocols=[protocol])
            assert len(ws.recv(timeout=10.0)) > 0, "the bridge passed no viser message"
            ws.socket.shutdown(socket.SHUT_RDWR)
            ws.socket.close()
            # The handler ends one way or the other: quietly, or with uvicorn's traceback.
            assert _until(lambda n=attempt: len(_bridge_ends(caplog)) > n or bool(_errors(caplog)))
            assert _errors(caplog) == []
            assert "the browser left" in _bridge_ends(caplog)[-1].getMessage()
        # A browser that says goodbye properly.
        with connect(f"ws://127.0.0.1:{port}/view3d", subprotocols=[protocol]) as ws:
            assert len(ws.recv(timeout=10.0)) > 0
        assert _until(lambda: len(_bridge_ends(caplog)) >= 4 or bool(_errors(caplog)))
    assert _errors(caplog) == []
    ends = _bridge_ends(caplog)
    assert all(r.levelno <= logging.INFO and r.exc_info is None for r in ends)


def _bridge_ends(caplog: pytest.LogCaptureFixture) -> list[logging.LogRecord]:
    return [
        r
        for r in caplog.records
        if r.name == _PROXY_LOGGER and r.getMessage().startswith("view3d bridge closed")
    ]


def test_the_3d_view_stopping_closes_the_browser_side_quietly(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG, logger=_PROXY_LOGGER)
    protocol = f"viser-v{viser.__version__}"
    with _serving(tmp_path) as (port, app):
        ws = connect(f"ws://127.0.0.1:{port}/view3d", subprotocols=[protocol])
        assert len(ws.recv(timeout=10.0)) > 0
        app.state.viser.server.stop()  # viser goes away
        with pytest.raises(ConnectionClosed) as info:
            while True:
                ws.recv(timeout=10.0)
        assert info.value.rcvd is not None and info.value.rcvd.code == 1001
        assert _until(lambda: bool(_bridge_ends(caplog)) or bool(_errors(caplog)))
        ws.close()
    assert _errors(caplog) == []
    assert "the 3D view closed" in _bridge_ends(caplog)[-1].getMessage()
