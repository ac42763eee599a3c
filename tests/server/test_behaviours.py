"""Learned behaviour networks in the console: ``/api/behaviours`` (list, switch, load) on a
real session, the switch reaching the navigator at the next cycle (under the planner too,
after a controller or planner switch and a reset), bad input refused naming what to change,
and every switch an event with who made it."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.fuzzy import TSNetwork, load_network
from core.nav.behaviours import wrap_deg
from core.record import read_recording
from tests.server.conftest import AUTH, TOKEN, make_client
from tests.server.learned_networks import HAND, document, learned_file

ALICE = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "alice-laptop"}
BOB = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "bob-tablet"}
MAX_STEERING_DEG = 30.0


def by_name(doc: dict[str, Any], name: str) -> dict[str, Any]:
    found = [b for b in doc["behaviours"] if b["name"] == name]
    assert len(found) == 1
    return found[0]


def steering_of(net: TSNetwork, turn_deg: float) -> float:
    """BBFH's low-level steering for a heading change (behaviours.steer)."""
    (raw,) = net.evaluate_one((wrap_deg(-turn_deg),))
    return max(-MAX_STEERING_DEG, min(MAX_STEERING_DEG, raw))


def explained(client: TestClient) -> tuple[float, float, int]:
    """(turn_deg, steering_deg, seq) of the state's BBFH explain."""
    state = client.get("/api/state").json()
    beh = state["explain"]["behaviour"]
    escape = state["explain"]["escape"]
    assert not escape.get("reversing", False), escape  # the escape negates the steering
    return beh["turn_deg"], beh["steering_deg"], state["seq"]


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with make_client(tmp_path, planner="none") as c:
        yield c


def test_every_network_is_listed_with_its_hand_tuned_curves(client: TestClient) -> None:
    r = client.get("/api/behaviours")
    assert r.status_code == 200, r.text
    doc = r.json()
    names = [b["name"] for b in doc["behaviours"]]
    assert names == [*HAND] or set(names) == set(HAND)
    assert doc["controller"] == "bbfh"
    wf = by_name(doc, "wall_following_left")
    assert wf["active"] == "hand-tuned" and wf["in_use"] is True
    assert [i["name"] for i in wf["inputs"]] == ["side_force", "front_force"]
    assert wf["outputs"] == ["turn_deg"]
    (hand,) = wf["sets"]
    assert hand["name"] == "hand-tuned" and hand["origin"] == "hand-tuned" and hand["active"]
    assert hand["fit"] is None and hand["loaded_by"] is None
    net = load_network(HAND["wall_following_left"])
    for k, curves in enumerate(hand["inputs"]):
        x = wf["inputs"][k]["x"]
        assert len(x) > 20 and x == sorted(x)
        terms = dict(net.inputs[k].terms)
        assert [t["label"] for t in curves["terms"]] == list(terms)
        for term in curves["terms"]:
            mf = terms[term["label"]]
            assert term["kind"] == mf.kind and term["params"] == list(mf.params)
            assert term["mu"] == pytest.approx([float(mf(v)) for v in x], abs=1e-4)
        # The span shows every term rising or falling: each reaches at least 0.9.
        assert all(max(t["mu"]) > 0.9 for t in curves["terms"])
    assert client.get("/api/behaviours/arbiter").json()["name"] == "arbiter"
    r = client.get("/api/behaviours/dance")
    assert r.status_code == 404 and "GET /api/behaviours" in r.json()["detail"]


@pytest.mark.parametrize("planner", ["none", "map"])
def test_a_switch_changes_the_command_at_the_next_cycle(planner: str, tmp_path: Path) -> None:
    with make_client(tmp_path, planner=planner) as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        start = client.get("/api/world").json()["map"]["starts"][0]
        # Facing 90 degrees away from the way on: the steering is far from zero.
        heading_rad = math.radians(start.get("heading_deg", 0.0)) + math.pi / 2
        body = {"x_m": start["x"], "y_m": start["y"], "heading_rad": heading_rad}
        assert client.put("/api/world/start", json=body, headers=AUTH).status_code == 200
        for _ in range(3):  # stop mode: the navigator steps, the robot stands still
            assert client.post("/api/run/step", headers=AUTH).status_code == 200
        hand = load_network(HAND["goal_seeking"])
        turn, steering, _ = explained(client)
        assert steering == pytest.approx(steering_of(hand, turn))

        doc = document("goal_seeking")
        r = client.post(
            "/api/behaviours/goal_seeking/sets", params={"file": "gs.json"}, json=doc, headers=AUTH
        )
        assert r.status_code == 201, r.text
        assert r.json()["active"] == "hand-tuned"  # loaded, not in use yet
        learned = load_network(doc)
        assert steering_of(learned, turn) != pytest.approx(steering_of(hand, turn))

        r = client.put("/api/behaviours/goal_seeking", json={"use": "gs.json"}, headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.json()["active"] == "gs.json"
        assert session.local_navigator.behaviours.goal_seeking == learned
        _, unchanged, _ = explained(client)
        assert unchanged == steering  # no cycle has run since the switch
        assert client.post("/api/run/step", headers=AUTH).status_code == 200
        turn, steering, _ = explained(client)
        assert steering == pytest.approx(steering_of(learned, turn))

        r = client.put("/api/behaviours/goal_seeking", json={"use": "hand-tuned"}, headers=AUTH)
        assert r.status_code == 200 and r.json()["active"] == "hand-tuned"
        assert client.post("/api/run/step", headers=AUTH).status_code == 200
        turn, steering, _ = explained(client)
        assert steering == pytest.approx(steering_of(hand, turn))


def test_loaded_sets_show_both_curves_and_the_fit(client: TestClient) -> None:
    r = client.post(
        "/api/behaviours/wall_following_left/sets",
        params={"file": "wf.json"},
        json=document("wall_following_left"),
        headers=AUTH,
    )
    assert r.status_code == 201, r.text
    wf = r.json()
    hand, learned = wf["sets"]
    assert (hand["name"], learned["name"]) == ("hand-tuned", "wf.json")
    assert learned["origin"] == "upload" and learned["loaded_by"] == "operator"
    assert learned["active"] is False and learned["version"] == hand["version"] + 1
    fit = learned["fit"]
    assert fit["method"] == "hybrid" and fit["outputs"] == ["turn_deg"]
    assert fit["held_out"] == {"before": [4.5], "after": [2.5]} and fit["pairs"] == 100
    # One x per input for both sets; the learned curves differ (premises scaled by 1.1).
    for k in range(2):
        n = len(wf["inputs"][k]["x"])
        h, lrn = hand["inputs"][k]["terms"], learned["inputs"][k]["terms"]
        assert all(len(t["mu"]) == n for t in h + lrn)
        assert [t["mu"] for t in h] != [t["mu"] for t in lrn]
    # The default name is the network's own and version.
    r = client.post(
        "/api/behaviours/wall_following_left/sets",
        json=document("wall_following_left"),
        headers=AUTH,
    )
    assert r.status_code == 201
    assert [s["name"] for s in r.json()["sets"]][-1] == "wall_following_left-v2.json"
    listed = by_name(client.get("/api/behaviours").json(), "wall_following_left")
    assert len(listed["sets"]) == 3


def test_bad_input_is_refused_saying_what_to_change(tmp_path: Path) -> None:
    with make_client(tmp_path, max_upload_mb="0.01") as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        gs = "/api/behaviours/goal_seeking"
        assert client.put(gs, json={"use": "hand-tuned"}).status_code == 401  # no token
        r = client.put("/api/behaviours/dance", json={"use": "hand-tuned"}, headers=AUTH)
        assert r.status_code == 404 and "goal_seeking" in r.json()["detail"]
        r = client.put(gs, json={"use": "nope.json"}, headers=AUTH)
        assert r.status_code == 422
        assert "use 'nope.json'" in r.json()["detail"] and "hand-tuned" in r.json()["detail"]
        r = client.put(gs, json={"set": "hand-tuned"}, headers=AUTH)
        assert r.status_code == 422 and "body field use is required" in r.json()["detail"]

        cases: list[tuple[dict[str, Any], str]] = []
        broken = document()
        broken["rules"][0]["if"] = {"heading_error_deg": "XX"}
        cases.append((broken, "body.rules[0].if: unknown term 'XX'"))
        wrong_kind = document()
        wrong_kind["inputs"][0]["terms"][1]["kind"] = "bell"
        cases.append((wrong_kind, "body.inputs[0].terms[1].kind: unknown membership kind"))
        cases.append(({"format": "nfnav-ts"}, "body: missing required key 'name'"))
        bad_fit = document()
        bad_fit["fit"]["rmse"]["held_out"]["after"] = ["low"]
        cases.append((bad_fit, "body.fit.rmse.held_out.after[0]: expected a finite number"))
        other_fit = document()
        other_fit["fit"]["outputs"] = ["turn_deg"]
        cases.append((other_fit, "body.fit.outputs"))
        cases.append((document("wall_following_left"), "goal_seeking needs inputs"))
        for doc, message in cases:
            r = client.post(f"{gs}/sets", json=doc, headers=AUTH)
            assert r.status_code == 422, (message, r.text)
            assert message in r.json()["detail"], r.json()["detail"]
        for bad, message in (("hand-tuned", "names the hand-tuned"), ("a\nb", "line break")):
            r = client.post(f"{gs}/sets", params={"file": bad}, json=document(), headers=AUTH)
            assert r.status_code == 422 and message in r.json()["detail"], r.text
        assert (
            client.post(
                f"{gs}/sets", params={"file": "gs.json"}, json=document(), headers=AUTH
            ).status_code
            == 201
        )
        r = client.post(f"{gs}/sets", params={"file": "gs.json"}, json=document(), headers=AUTH)
        assert r.status_code == 409 and "?file=NAME" in r.json()["detail"]
        # Larger than --max-upload-mb (0.01 MiB): refused before it is read.
        huge = document("arbiter")
        assert len(json.dumps(huge)) > 0.01 * 2**20
        r = client.post("/api/behaviours/arbiter/sets", json=huge, headers=AUTH)
        assert r.status_code == 413 and r.json()["type"] == "error"
        # Another client holds the lease: no switch, no load.
        assert client.post("/api/lease", json={"name": "Bob"}, headers=BOB).status_code == 200
        r = client.put(gs, json={"use": "gs.json"}, headers=ALICE)
        assert r.status_code == 409 and "Bob" in r.json()["detail"]
        r = client.post(f"{gs}/sets", params={"file": "x.json"}, json=document(), headers=ALICE)
        assert r.status_code == 409
        sets = session.behaviour_sets
        assert sets.active("goal_seeking") == "hand-tuned"
        assert [s.name for s in sets.sets("goal_seeking")] == ["hand-tuned", "gs.json"]


def test_a_switch_is_an_event_with_who_made_it(tmp_path: Path) -> None:
    rec_dir = tmp_path / "recordings"
    with make_client(tmp_path, record_dir=str(rec_dir)) as client:
        assert client.post("/api/lease", json={"name": "Alice"}, headers=ALICE).status_code == 200
        started = client.post("/api/record/start", headers=ALICE).json()
        wf = "/api/behaviours/wall_following_left"
        params = {"file": "wf.json"}
        doc = document("wall_following_left")
        assert client.post(f"{wf}/sets", params=params, json=doc, headers=ALICE).status_code == 201
        version = client.get("/api/params").json()["version"]
        assert client.put(wf, json={"use": "wf.json"}, headers=ALICE).status_code == 200
        assert client.get("/api/params").json()["version"] == version + 1
        # Choosing what is in use already changes nothing (no event, no new version).
        assert client.put(wf, json={"use": "wf.json"}, headers=ALICE).status_code == 200
        assert client.get("/api/params").json()["version"] == version + 1
        assert client.put(wf, json={"use": "hand-tuned"}, headers=ALICE).status_code == 200
        assert client.post("/api/record/stop", headers=ALICE).status_code == 200
    rec = read_recording(rec_dir / started["file"])
    marks = [(m["kind"], m["detail"], m["who"]) for _t, m in rec.get("/events")]
    ours = [m for m in marks if m[0] == "behaviours"]
    assert ours == [
        ("behaviours", "wall_following_left: loaded wf.json", "Alice"),
        ("behaviours", "wall_following_left: hand-tuned -> wf.json", "Alice"),
        ("behaviours", "wall_following_left: wf.json -> hand-tuned", "Alice"),
    ]
    assert rec.meta["behaviour_params"] == {}  # the recording began on the hand-tuned ones


def test_the_choice_survives_controller_and_planner_switches_and_resets(tmp_path: Path) -> None:
    path = learned_file(tmp_path / "gs_learned.json")
    learned = load_network(path)
    flags = {"behaviour_params": [f"goal_seeking={path}"], "planner": "map"}
    with make_client(tmp_path, **flags) as client:
        session = client.app.state.session  # type: ignore[attr-defined]

        def uses_learned() -> bool:
            net = session.local_navigator.behaviours.goal_seeking
            return bool(net == learned)

        gs = by_name(client.get("/api/behaviours").json(), "goal_seeking")
        assert gs["active"] == "gs_learned.json" and gs["in_use"] is True
        learned_set = gs["sets"][1]
        assert learned_set["origin"] == "command-line" and learned_set["fit"]["pairs"] == 100
        assert uses_learned() and session.navigator is not session.local_navigator
        assert client.post("/api/run/step", headers=AUTH).status_code == 200
        assert client.post("/api/run/reset", headers=AUTH).status_code == 200
        assert uses_learned()
        assert client.put("/api/planner", json={"planner": "none"}, headers=AUTH).is_success
        assert uses_learned() and session.navigator is session.local_navigator
        assert client.put("/api/controller", json={"name": "crbc"}, headers=AUTH).is_success
        assert uses_learned()
        assert client.put("/api/controller", json={"name": "vfh"}, headers=AUTH).is_success
        gs = by_name(client.get("/api/behaviours").json(), "goal_seeking")
        assert gs["in_use"] is False and gs["active"] == "gs_learned.json"
        # Chosen while no controller has the networks: taken up when one runs.
        r = client.put("/api/behaviours/goal_seeking", json={"use": "hand-tuned"}, headers=AUTH)
        assert r.status_code == 200 and r.json()["in_use"] is False
        assert client.put("/api/controller", json={"name": "bbfh"}, headers=AUTH).is_success
        assert not uses_learned()
        r = client.put(
            "/api/behaviours/goal_seeking", json={"use": "gs_learned.json"}, headers=AUTH
        )
        assert r.status_code == 200 and uses_learned()


def test_edits_stay_with_their_set_and_the_saved_terms_are_hand_tuned(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with make_client(tmp_path, data_dir=str(data)) as client:
        gs = "/api/behaviours/goal_seeking"
        assert client.post(
            f"{gs}/sets", params={"file": "gs.json"}, json=document(), headers=AUTH
        ).is_success
        assert client.put(gs, json={"use": "gs.json"}, headers=AUTH).is_success
        version = client.get("/api/params").json()["version"]
        edit = {"goal_seeking": {"heading_error_deg": {"CE": {"params": [0.0, 7.0]}}}}
        body = {"version": version, "terms": edit}
        assert client.put("/api/params/membership", json=body, headers=AUTH).is_success
        saved = json.loads((data / "params.json").read_text())
        hand = load_network(HAND["goal_seeking"])
        terms = saved["controllers"]["bbfh"]["membership"]["goal_seeking"]["heading_error_deg"]
        assert terms["NE"]["params"] == list(dict(hand.inputs[0].terms)["NE"].params)
        assert client.put(gs, json={"use": "hand-tuned"}, headers=AUTH).is_success
        r = client.put(gs, json={"use": "gs.json"}, headers=AUTH)
        learned = next(s for s in r.json()["sets"] if s["name"] == "gs.json")
        ce = next(t for t in learned["inputs"][0]["terms"] if t["label"] == "CE")
        assert ce["params"] == [0.0, 7.0]  # the edit made while gs.json drove is still there
