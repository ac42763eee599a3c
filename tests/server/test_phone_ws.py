"""The phone as the robot's IMU through the console: ``--hub phone``, the websocket
``/phone/ws`` (server/phone.py) on the real server with the emulated P3-AT; samples that
say the phone turns left turn the estimate left."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
from server.phone import PHONE_PROTOCOL
from tests.drivers.emulator_helpers import START
from tests.server.conftest import AUTH, TOKEN, make_client
from tests.server.test_p3at_backend import console, kernels_loaded, robot_map  # noqa: F401
from tests.server.test_run import wait_for

G = 9.80665


@pytest.fixture
def emulator() -> Iterator[DeviceServer[P3ATDevice]]:
    dev = P3ATDevice(robot_map(), START, EmulatorConfig())
    with DeviceServer(dev, port=0) as srv:
        yield srv


def sample(t_ms: float, alpha_dps: float, heading_deg: float) -> str:
    return json.dumps(
        {
            "type": "imu",
            "t_ms": t_ms,
            "accel_mps2": [0.0, 0.0, G],
            "rotation_rate_dps": [alpha_dps, 0.0, 0.0],
            "mag_ut": None,
            "heading_deg": heading_deg % 360.0,
        }
    )


def heading(client: TestClient) -> float:
    est = client.get("/api/state").json()["pose_est"]
    assert est is not None
    return float(est["heading_rad"])


def test_the_phone_turning_left_turns_the_estimate_left(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url, hub_url="phone") as client:
        st = wait_for(client, lambda s: s["link"] is not None and s["link"]["sip_count"] > 3, 10.0)
        assert st["link"]["hub"]["url"] == "phone"
        assert st["link"]["hub"]["state"] == "disconnected"
        with client.websocket_connect(
            "/phone/ws", subprotocols=[PHONE_PROTOCOL], headers=AUTH
        ) as ws:
            t0_ms, compass = 1.7e12, 0.0
            for i in range(25):  # 0.5 s still, heading 0 (north)
                ws.send_text(sample(t0_ms + 20.0 * i, 0.0, compass))
                time.sleep(0.02)
            st = wait_for(client, lambda s: s["link"]["hub"]["state"] == "connected", 10.0)
            before = heading(client)
            for i in range(25, 100):  # 1.5 s turning left (CCW seen from above) at 60 deg/s
                compass -= 60.0 * 0.02  # compass heading (clockwise) falls
                ws.send_text(sample(t0_ms + 20.0 * i, 60.0, compass))
                time.sleep(0.02)
            # World heading is CCW: it grows by ~90 deg once the samples are in (a busy
            # machine may take a while: the wait is not what is tested).
            deadline = time.monotonic() + 10.0
            while True:
                turned = math.degrees(math.remainder(heading(client) - before, math.tau))
                if 45.0 < turned < 135.0 or time.monotonic() > deadline:
                    break
                time.sleep(0.05)
            assert 45.0 < turned < 135.0, turned
            statuses = [json.loads(ws.receive_text()) for _ in range(2)]  # one a second
            assert all(m["type"] == "status" for m in statuses)
            assert statuses[-1]["samples"] > statuses[0]["samples"] > 0
            assert statuses[-1]["clock_offset_s"] is not None
            assert 0.0 <= statuses[-1]["delay_s"] < 1.5  # within the hub's silence timeout
        # The page is gone: after the hub's timeout the link is lost (the robot stays in stop).
        st = wait_for(client, lambda s: s["link"]["hub"]["state"] == "lost", 10.0)
        assert "silent" in st["link"]["hub"]["reason"] and st["mode"] == "stop"


def test_bad_messages_get_one_answer_and_are_counted(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url, hub_url="phone") as client:
        with client.websocket_connect(
            "/phone/ws", subprotocols=[PHONE_PROTOCOL], headers=AUTH
        ) as ws:
            ws.send_text("hello")
            answer = json.loads(ws.receive_text())
            assert answer["type"] == "error" and "not JSON" in answer["detail"]
            ws.send_text('{"type": "imu"}')
            ws.send_bytes(b"\x00")
            ws.send_text(sample(1000.0, 0.0, 0.0))  # a good one still counts
            status = json.loads(ws.receive_text())  # the next message is the status, not
            assert status["type"] == "status"  # another error
            assert status["samples"] == 1
        st = wait_for(client, lambda s: s["link"]["hub"]["bad_lines"] == 3, 10.0)
        assert st["link"]["hub"]["bad_lines"] == 3


def test_sending_needs_the_token_even_on_loopback(
    tmp_path: Path, emulator: DeviceServer[P3ATDevice]
) -> None:
    with console(tmp_path, emulator.url, hub_url="phone") as client:
        with (
            pytest.raises(WebSocketDisconnect) as refused,
            client.websocket_connect("/phone/ws", subprotocols=[PHONE_PROTOCOL]) as ws,
        ):
            ws.receive_text()
        assert refused.value.code == 1008 and "token" in refused.value.reason
        # The page's sign-in: /phone?token=T sets the cookie and leaves the address bar.
        r = client.get(f"/phone?token={TOKEN}", follow_redirects=False)
        if r.status_code == 404:
            pytest.skip("the web app is not built (make web)")
        assert r.status_code == 303 and r.headers["location"] == "/phone"
        assert "nfnav_token" in r.cookies
        with client.websocket_connect("/phone/ws", subprotocols=[PHONE_PROTOCOL]) as ws:
            ws.send_text(sample(1000.0, 0.0, 0.0))  # the cookie carried the token
        page = client.get("/phone")
        assert page.status_code == 200 and "phone-start" in page.text


def test_a_console_without_a_phone_hub_refuses(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        with (
            pytest.raises(WebSocketDisconnect) as refused,
            client.websocket_connect(
                "/phone/ws", subprotocols=[PHONE_PROTOCOL], headers=AUTH
            ) as ws,
        ):
            ws.receive_text()
        assert refused.value.code == 1008 and "--hub phone" in refused.value.reason
