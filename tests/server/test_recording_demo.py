"""Demonstrations marked in the console (``POST /api/record/demo``): a real session records,
an operator marks a demonstration and drives by teleop; the file read back holds exactly
that stretch, and ``nfnav train`` (its entry point, in-process) learns from its cycles."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from cli.main import main
from core.learn import load_demos
from core.nav.params import load_bbfh_params
from core.nav.registry import BEHAVIOUR_NETWORKS
from core.record import channels as ch
from core.record import demo_segments, read_recording
from tests.server.conftest import make_client
from tests.server.test_recording import ALICE, BOB, wait_for

BEHAVIOUR = "wall_following_left"


@pytest.fixture
def rec_dir(tmp_path: Path) -> Path:
    return tmp_path / "recordings"


@pytest.fixture
def client(tmp_path: Path, rec_dir: Path) -> Iterator[TestClient]:
    with make_client(tmp_path, speed="4", record_dir=str(rec_dir)) as c:
        assert c.post("/api/lease", json={"name": "Alice"}, headers=ALICE).status_code == 200
        yield c


def demo(client: TestClient, behaviour: str, headers: dict[str, str] = ALICE) -> dict[str, object]:
    r = client.post("/api/record/demo", json={"behaviour": behaviour}, headers=headers)
    assert r.status_code == 200, r.text
    body: dict[str, object] = r.json()
    return body


def drive(client: TestClient, wall_s: float, speed_mps: float, turn_radps: float) -> None:
    """Teleop commands at about 10 Hz for ``wall_s`` seconds of wall time."""
    body = {"speed_mps": speed_mps, "turn_rate_radps": turn_radps}
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        assert client.post("/api/teleop", json=body, headers=ALICE).status_code == 200
        time.sleep(0.1)


def test_a_console_demonstration_is_marked_and_nfnav_train_learns_from_it(
    client: TestClient, rec_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    started = client.post("/api/record/start", params={"name": "wf-demo"}, headers=ALICE).json()
    assert started["demo_for"] is None and started["demo_behaviours"] == list(BEHAVIOUR_NETWORKS)
    assert client.put("/api/mode", json={"mode": "teleop"}, headers=ALICE).status_code == 200
    drive(client, 0.5, 0.3, 0.0)  # driven by hand, but not marked as a demonstration
    marked = demo(client, BEHAVIOUR)
    assert marked["demo_for"] == BEHAVIOUR and marked["demo_by"] == "Alice"
    st = wait_for(client, lambda s: s["record"]["demo_for"] == BEHAVIOUR)
    assert st["record"]["demo_by"] == "Alice"
    drive(client, 2.0, 0.3, 0.15)
    ended = demo(client, "end")
    assert ended["demo_for"] is None and ended["demo_by"] is None
    assert client.get("/api/record").json()["demo_for"] is None
    drive(client, 0.5, 0.3, -0.15)  # after the end: not part of the demonstration
    r = client.post("/api/record/stop", headers=ALICE)
    assert r.status_code == 200, r.text

    path = rec_dir / "wf-demo.mcap"
    rec = read_recording(path)
    assert not rec.truncated
    segments = demo_segments(rec)
    assert len(segments) == 1
    start_s, end_s, behaviour, who = segments[0]
    assert (behaviour, who) == (BEHAVIOUR, "Alice")
    assert 0.0 < start_s < end_s < rec.end_time_s and math.isfinite(end_s)
    # The teleop cycles are marked as overridden, inside the stretch and outside it.
    states = rec.get(ch.NAV_STATE)
    inside = [s for t, s in states if start_s <= t < end_s]
    outside = [s for t, s in states if not start_s <= t < end_s]
    assert sum(s["overridden"] for s in inside) >= 0.8 * len(inside) > 20
    assert any(s["overridden"] for s in outside)

    demos = load_demos([path], BEHAVIOUR)
    assert len(demos) > 20
    assert all(start_s <= t < end_s for t in demos.time_s)
    assert demos.skipped.get("other_demo", 0) > 0  # the cycles outside the stretch

    out = tmp_path / "wf.json"
    argv = ["train", "--demos", str(path), "--behaviour", BEHAVIOUR, "--out", str(out)]
    code = main([*argv, "--holdout", "0", "--epochs", "3"])
    text = capsys.readouterr()
    assert code == 0, text.err
    assert f"{BEHAVIOUR}: {len(demos)} demonstration cycles" in text.out and out.is_file()


def test_stopping_the_recording_ends_the_demonstration(client: TestClient, rec_dir: Path) -> None:
    client.post("/api/record/start", params={"name": "cut"}, headers=ALICE)
    assert client.put("/api/mode", json={"mode": "teleop"}, headers=ALICE).status_code == 200
    demo(client, "obstacle_avoidance")
    demo(client, BEHAVIOUR)  # another behaviour from here on: the first stretch ends
    drive(client, 0.5, 0.3, 0.1)
    stopped = client.post("/api/record/stop", headers=ALICE).json()
    assert stopped["demo_for"] is None
    assert client.get("/api/state").json()["record"]["demo_for"] is None
    rec = read_recording(rec_dir / "cut.mcap")
    segments = demo_segments(rec)
    assert [(b, w) for _, _, b, w in segments] == [
        ("obstacle_avoidance", "Alice"),
        (BEHAVIOUR, "Alice"),
    ]
    assert segments[0][1] == segments[1][0]
    assert math.isfinite(segments[1][1])  # the stop wrote the end mark
    demo_marks = [m["detail"] for _, m in rec.get(ch.EVENTS) if m["kind"] == "demo"]
    assert demo_marks == ["obstacle_avoidance", BEHAVIOUR, "end"]
    # A new recording starts without a demonstration.
    again = client.post("/api/record/start", params={"name": "next"}, headers=ALICE).json()
    assert again["demo_for"] is None


def test_demo_marks_are_refused_without_a_recording_an_unknown_behaviour_or_the_lease(
    client: TestClient,
) -> None:
    r = client.post("/api/record/demo", json={"behaviour": BEHAVIOUR}, headers=ALICE)
    assert r.status_code == 409
    assert "nothing is being recorded" in r.json()["detail"]
    assert "POST /api/record/start" in r.json()["detail"]

    client.post("/api/record/start", headers=ALICE)
    r = client.post("/api/record/demo", json={"behaviour": "wall_following"}, headers=ALICE)
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "'wall_following'" in detail
    assert all(name in detail for name in BEHAVIOUR_NETWORKS) and "'end'" in detail
    r = client.post("/api/record/demo", json={"behaviour": "end"}, headers=ALICE)
    assert r.status_code == 409 and "no demonstration" in r.json()["detail"]
    r = client.post("/api/record/demo", json={"behaviour": BEHAVIOUR}, headers=BOB)
    assert r.status_code == 409  # Bob does not hold the lease
    r = client.post("/api/record/demo", json={"behaviour": BEHAVIOUR})
    assert r.status_code == 401
    assert client.get("/api/record").json()["demo_for"] is None


def test_a_console_recording_names_the_goal_seeking_file_training_inverts_with(
    client: TestClient, rec_dir: Path
) -> None:
    # The console drives on another goal-seeking set (here the hand-tuned file under another
    # name): the recording names its file, so training inverts the commands with it.
    hand = load_bbfh_params().behaviour_files["goal_seeking"]
    network = json.loads(hand.read_text(encoding="utf-8"))
    r = client.post("/api/behaviours/goal_seeking/sets?file=gs.json", json=network, headers=ALICE)
    assert r.status_code == 201, r.text
    r = client.put("/api/behaviours/goal_seeking", json={"use": "gs.json"}, headers=ALICE)
    assert r.status_code == 200, r.text
    client.post("/api/record/start", params={"name": "gs"}, headers=ALICE)
    assert client.put("/api/mode", json={"mode": "teleop"}, headers=ALICE).status_code == 200
    demo(client, BEHAVIOUR)
    drive(client, 1.0, 0.3, 0.1)
    client.post("/api/record/stop", headers=ALICE)
    path = rec_dir / "gs.mcap"
    meta = read_recording(path).meta
    assert meta["behaviour_params"] == {"goal_seeking": "gs.json"}
    files = meta["behaviour_files"]
    assert isinstance(files, dict) and Path(files["goal_seeking"]).is_file()
    demos = load_demos([path], BEHAVIOUR)
    assert len(demos) > 0 and demos.notes == ()  # no "cannot be read" for the set's name
