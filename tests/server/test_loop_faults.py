"""Faults in the loop: a navigator that raises, returns NaN or hangs, a localiser that gives a
NaN pose. In each case the robot stops, the run pauses, the console says why in
``stop_reason``, the loop goes on serving the state, and the log has one warning line for the
event (no traceback, nothing at ERROR).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.loc.localiser import Estimate, Localiser, LocInput
from core.maps.model import Map
from core.nav.base import Navigator
from core.types import Command, Observation
from tests.server.conftest import AUTH, make_client
from tests.server.test_run import wait_for


class FaultyNavigator:
    """The session's own navigator (without the planner, which would wrap it), until step
    ``after``; then ``fault`` at every step ("hang": once)."""

    def __init__(self, inner: Navigator, after: int, fault: str) -> None:
        self.inner, self.after, self.fault, self.steps = inner, after, fault, 0
        self.name = inner.name

    def reset(self, world_map: Map | None = None) -> None:
        self.inner.reset(world_map)

    def step(self, observation: Observation) -> Command:
        self.steps += 1
        command = self.inner.step(observation)
        if self.steps <= self.after:
            return command
        if self.fault == "raise":
            raise RuntimeError("sonar table index out of range")
        if self.fault == "nan":
            return Command(math.nan, 0.1)
        if self.fault == "hang" and self.steps == self.after + 1:
            time.sleep(1.5)  # 15 control periods of 0.1 s
        return command

    def explain(self) -> dict[str, object]:
        return self.inner.explain()

    @property
    def goal_reached(self) -> bool:
        return self.inner.goal_reached


class NaNLocaliser:
    """The real localiser, whose estimate turns to NaN after ``after`` steps."""

    def __init__(self, inner: Localiser, after: int) -> None:
        self.inner, self.after, self.steps = inner, after, 0

    def step(self, observation: LocInput) -> Estimate:
        self.steps += 1
        est = self.inner.step(observation)
        if self.steps <= self.after:
            return est
        return replace(est, pose=replace(est.pose, x_m=math.nan))


def _records(caplog: pytest.LogCaptureFixture) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.name.startswith(("server", "core"))]


def _faulted(client: TestClient, caplog: pytest.LogCaptureFixture, expect: str) -> None:
    st = wait_for(client, lambda s: s["run_state"] == "paused", 30.0)
    assert st["mode"] == "stop" and expect in str(st["stop_reason"]), st["stop_reason"]
    assert st["speed_mps"] == pytest.approx(0.0, abs=1e-9)
    # The loop still runs and serves the state: the same answer, with its seq, on demand.
    seq = st["seq"]
    again = client.get("/api/state").json()
    assert again["seq"] >= seq and again["stop_reason"] == st["stop_reason"]
    records = _records(caplog)
    stopped = [r for r in records if r.getMessage().startswith("robot stopped:")]
    assert len(stopped) == 1, [r.getMessage() for r in records]
    assert expect in stopped[0].getMessage() and stopped[0].levelno == logging.WARNING
    assert not [r for r in records if r.levelno >= logging.ERROR or r.exc_info]


@pytest.mark.parametrize(
    ("fault", "expect"),
    [
        ("raise", "control cycle failed: RuntimeError: sonar table index out of range"),
        ("nan", "navigator: the command is not finite (speed nan m/s"),
        ("hang", "control cycle overran"),
    ],
)
def test_a_faulty_navigator_stops_the_robot_and_says_why(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, fault: str, expect: str
) -> None:
    caplog.set_level(logging.INFO)
    with make_client(tmp_path, speed="1", planner="none") as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        session.install_navigator(FaultyNavigator(session.navigator, after=5, fault=fault))
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        _faulted(client, caplog, expect)
        # The operator can start again: the fault is not latched in the loop.
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        if fault != "hang":  # raise and nan fault on every step: stopped again, one more line
            st = wait_for(client, lambda s: s["run_state"] == "paused", 30.0)
            assert expect in str(st["stop_reason"])
        else:  # the hang was once: it drives on
            st = wait_for(client, lambda s: s["speed_mps"] > 0.05, 30.0)
            assert st["mode"] == "auto" and st["stop_reason"] == ""


def test_a_localiser_giving_nan_stops_the_robot_before_the_navigator_sees_it(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO)
    with make_client(tmp_path, speed="1", localiser=True) as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        localisation = session.backend.loop.localisation
        assert localisation is not None
        localisation.localiser = NaNLocaliser(localisation.localiser, after=20)
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        _faulted(client, caplog, "localiser: the pose is not finite (x nan")


def test_a_faulty_single_step_is_an_answer_not_a_server_error(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO)
    with make_client(tmp_path, planner="none") as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        session.install_navigator(FaultyNavigator(session.navigator, after=0, fault="raise"))
        r = client.post("/api/run/step", headers=AUTH)
        assert r.status_code == 200, r.text
        st = client.get("/api/state").json()
        assert st["mode"] == "stop" and "sonar table index" in st["stop_reason"]
        assert not [r for r in _records(caplog) if r.levelno >= logging.ERROR or r.exc_info]


@pytest.mark.slow
def test_a_link_that_flaps_every_second_for_a_minute_stops_the_robot_each_time(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """The emulated P3-AT's TCP link is cut every second for 60 s while an operator keeps
    choosing teleop again and holding a key. Each cut stops the console with the driver's
    reason, the robot moves only after the operator chose teleop again, the loop keeps
    publishing the state, and each cut is one warning line."""
    from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
    from tests.drivers.emulator_helpers import START
    from tests.server.test_p3at_backend import console, robot_map

    caplog.set_level(logging.INFO)
    flaps, period_s = 60, 1.0
    dev = P3ATDevice(robot_map(), START, EmulatorConfig())
    with DeviceServer(dev, port=0) as srv, console(tmp_path, srv.url) as client:
        wait_for(client, lambda s: s["link"]["state"] == "connected", 10.0)
        done = threading.Event()
        stops: list[str] = []
        moved_while_stopped: list[float] = []
        windows: list[bool] = []  # per 0.3 s watch: stopped throughout or not
        seq_gaps_s: list[float] = []
        # The operator's requests for teleop: [sent, answered] (monotonic s; answered is
        # inf until the answer came). The mode changed somewhere in between.
        teleop_asked: list[list[float]] = []

        def operator() -> None:
            last_seq, last_change = -1, time.monotonic()
            mode = "stop"
            while not done.is_set():
                st = client.get("/api/state").json()
                now = time.monotonic()
                if st["seq"] != last_seq:
                    seq_gaps_s.append(now - last_change)
                    last_seq, last_change = st["seq"], now
                if st["mode"] == "stop" and mode == "teleop":
                    stops.append(str(st["stop_reason"]))
                mode = st["mode"]
                if mode == "stop" and st["link"]["state"] == "connected":
                    asked = [time.monotonic(), math.inf]
                    teleop_asked.append(asked)
                    client.put("/api/mode", json={"mode": "teleop"}, headers=AUTH)
                    asked[1] = time.monotonic()
                elif mode == "teleop":
                    client.post(
                        "/api/teleop", json={"speed_mps": 0.2, "turn_rate_radps": 0.6},
                        headers=AUTH,
                    )  # fmt: skip
                time.sleep(0.05)

        def watch_robot() -> None:  # the robot may coast, but never speed up, when stopped
            while not done.is_set():
                since = time.monotonic()
                st = client.get("/api/state").json()
                with srv.lock:
                    v0 = abs(srv.device.motion.speed_mps)
                time.sleep(0.3)
                with srv.lock:
                    v1 = abs(srv.device.motion.speed_mps)
                again = client.get("/api/state").json()
                until = time.monotonic()
                # Stopped at both ends of the window is not stopped throughout when the
                # operator's teleop request may have landed in between (and the next cut
                # stopped the robot again).
                chosen = any(a <= until and b >= since for a, b in list(teleop_asked))
                stopped = st["mode"] == "stop" and again["mode"] == "stop" and not chosen
                windows.append(stopped)
                if stopped and v1 > v0 + 0.02:
                    moved_while_stopped.append(v1)

        workers = [threading.Thread(target=f, daemon=True) for f in (operator, watch_robot)]
        for w in workers:
            w.start()
        for _ in range(flaps):
            time.sleep(period_s)
            srv.drop_client()
        done.set()
        for w in workers:
            w.join(timeout=10.0)
        st = wait_for(client, lambda s: s["link"]["state"] == "connected", 10.0)
    assert st["link"]["reconnects"] >= flaps // 2
    # The driver's reason either way: the cut itself, or (a busy machine starving this
    # process's emulator thread) its SIP watchdog firing before the cut.
    driver_reasons = ("link lost", "no SIP")
    assert len(stops) >= flaps // 2, stops[:5]
    assert all(any(k in r for k in driver_reasons) for r in stops), stops[:5]
    assert not moved_while_stopped
    assert sum(windows) >= 10, f"only {sum(windows)} of {len(windows)} windows were stopped"
    assert max(seq_gaps_s) < 2.0  # cycles go on while the link is down (0.3 s apart)
    records = _records(caplog)
    lost = [
        r for r in records if any(f"P3-AT stopped: {k}" in r.getMessage() for k in driver_reasons)
    ]
    assert flaps // 2 <= len(lost) <= flaps
    assert not [r for r in records if r.levelno >= logging.ERROR or r.exc_info]
    assert not [r for r in records if r.getMessage().startswith("robot stopped:")]


def test_a_viewer_sending_garbage_is_told_once_and_the_others_keep_watching(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    import json

    from server.ws import IGNORED_DETAIL, PROTOCOL

    def next_json(ws: object) -> dict[str, object]:  # skips the binary grid frames
        while True:
            message = ws.receive()  # type: ignore[attr-defined]
            if message.get("text") is not None:
                return json.loads(message["text"])  # type: ignore[no-any-return]

    caplog.set_level(logging.INFO)
    with (
        make_client(tmp_path, speed="1") as client,
        client.websocket_connect("/ws", subprotocols=[PROTOCOL]) as rude,
        client.websocket_connect("/ws", subprotocols=[PROTOCOL]) as polite,
    ):
        assert next_json(rude)["type"] == "snapshot"
        assert next_json(polite)["type"] == "snapshot"
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        rude.send_bytes(b"\x00\xff" * 100)
        rude.send_text("{not json")
        rude.send_text("[" * 50_000)
        rude.send_text('{"type": "teleop", "speed_mps": 5}')
        rude.send_text('{"type": "ping", "t": 7}')
        seen: list[str] = []
        while "pong" not in seen:  # the answers come in order, between the deltas
            msg = next_json(rude)
            seen.append(str(msg["type"]))
            if msg["type"] == "error":
                assert msg["detail"] == IGNORED_DETAIL
        assert seen.count("error") == 1
        deltas = [next_json(polite)["type"] for _ in range(5)]
        assert set(deltas) <= {"delta", "world"} and "delta" in deltas
        st = client.get("/api/state").json()
        assert st["run_state"] == "running" and st["mode"] == "auto"
    lines = [r for r in _records(caplog) if "cannot use" in r.getMessage()]
    assert len(lines) == 1 and lines[0].levelno == logging.INFO
    assert not [r for r in _records(caplog) if r.levelno >= logging.ERROR or r.exc_info]
