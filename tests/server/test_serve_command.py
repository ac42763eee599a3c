from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from cli.main import main
from server.app import create_app
from server.settings import load_settings
from tests.server.conftest import TOKEN


def test_serve_refuses_a_public_bind_without_token(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--host", "0.0.0.0", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "needs a token" in err and "--token" in err


def test_serve_rejects_an_unknown_map(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--map", "atlantis", "--port", "0"]) == 2
    assert "cluttered" in capsys.readouterr().err  # lists the built-in maps


def test_remote_websocket_viewer_needs_the_token(tmp_path: Path) -> None:
    flags = {"token": TOKEN, "maps_dir": str(tmp_path), "host": "0.0.0.0"}  # on the LAN
    app = create_app(load_settings(flags, {}))
    with TestClient(app, client=("192.0.2.7", 5000)) as remote:
        with (
            pytest.raises(WebSocketDisconnect) as info,
            remote.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws,
        ):
            ws.receive_text()
        assert info.value.code == 1008
        with remote.websocket_connect(f"/ws?token={TOKEN}", subprotocols=["nfnav.v1"]) as ws:
            assert ws.receive_json()["type"] == "snapshot"


def test_serve_port_is_the_robot_when_it_is_a_url(capsys: pytest.CaptureFixture[str]) -> None:
    # A URL for --port means the robot's port: without --backend p3at that is a mistake.
    assert main(["serve", "--port", "socket://127.0.0.1:8101"]) == 2
    assert "add --backend p3at" in capsys.readouterr().err
    # With the backend but nobody answering: exit 1, naming the address and the emulator.
    code = main(["serve", "--backend", "p3at", "--port", "socket://127.0.0.1:9", "--no-3d"])
    assert code == 1
    err = capsys.readouterr().err
    assert "127.0.0.1:9" in err and "nfnav emulate p3at" in err
    assert main(["serve", "--backend", "p3at", "--http-port", "0"]) == 2
    assert "needs the robot's port" in capsys.readouterr().err


def test_serve_limit_flags_reach_the_settings_and_bad_ones_are_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["serve", "--port", "0", "--no-3d", "--max-upload-mb", "-1"]) == 2
    assert "max_upload_mb" in capsys.readouterr().err
    assert main(["serve", "--port", "0", "--no-3d", "--cors-origins", "*"]) == 2
    assert "list the origins" in capsys.readouterr().err
    assert main(["serve", "--port", "0", "--no-3d", "--lease-burst", "0"]) == 2
    assert "lease_burst" in capsys.readouterr().err
