"""The tuning panel's server side: dry runs, the package's defaults, saved parameter sets,
and ``--params FILE`` on ``nfnav serve`` and ``nfnav run`` (a saved set round trip)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from cli.main import main
from core.loc.params import load_localiser_params
from core.loop import ONBOARD_LOCALISER_PARAMS
from core.plan.factory import make_controller
from core.robots import load_robot
from server.params_store import ParamsFileError, read_snapshot
from server.tuning import PARAM_SETS_DIR, apply_param_set
from tests.server.conftest import AUTH, make_client

# A wide centre term: goal seeking steers much more gently near the goal's bearing.
WIDE_CE = {"goal_seeking": {"heading_error_deg": {"CE": {"params": [0.0, 40.0]}}}}


def _edit(client: TestClient, terms: object = WIDE_CE, rssi_db2: float = 9.0) -> int:
    v = client.get("/api/params/membership").json()["version"]
    r = client.put("/api/params/membership", json={"version": v, "terms": terms}, headers=AUTH)
    assert r.status_code == 200, r.text
    body = {"version": v + 1, "noises": {"position.r_rssi_db2": rssi_db2}}
    r = client.put("/api/params/localiser", json=body, headers=AUTH)
    assert r.status_code == 200, r.text
    return int(r.json()["version"])


def test_a_dry_run_validates_without_applying(client: TestClient) -> None:
    session = client.app.state.session  # type: ignore[attr-defined]
    nav = session.local_navigator
    got = client.get("/api/params/membership").json()
    v = got["version"]
    body = {"version": v, "terms": WIDE_CE}
    r = client.put("/api/params/membership?dry_run=true", json=body, headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.json()["version"] == v
    assert r.json()["terms"]["goal_seeking"]["heading_error_deg"]["CE"]["params"] == [0.0, 40.0]
    assert client.get("/api/params/membership").json() == got  # nothing applied
    assert session.local_navigator is nav and session.params_version == v
    negative = {"goal_seeking": {"heading_error_deg": {"CE": {"params": [0.0, -1.0]}}}}
    bad = {"version": v, "terms": negative}
    r = client.put("/api/params/membership?dry_run=true", json=bad, headers=AUTH)
    assert r.status_code == 422 and "terms.goal_seeking" in r.json()["detail"]
    assert "width a must be > 0" in r.json()["detail"]
    old = {**body, "version": v - 1}
    stale = client.put("/api/params/membership?dry_run=true", json=old, headers=AUTH)
    assert stale.status_code == 409
    noise = client.get("/api/params/localiser").json()
    r = client.put(
        "/api/params/localiser?dry_run=true",
        json={"version": v, "noises": {"position.r_rssi_db2": 12.5}},
        headers=AUTH,
    )
    assert r.status_code == 200 and r.json()["noises"]["position.r_rssi_db2"] == 12.5
    assert client.get("/api/params/localiser").json() == noise
    r = client.put(
        "/api/params/localiser?dry_run=true",
        json={"version": v, "noises": {"position.r_rssi_db2": -3}},
        headers=AUTH,
    )
    assert r.status_code == 422 and "noises.position.r_rssi_db2" in r.json()["detail"]


def test_defaults_are_the_package_values_whatever_the_edits(client: TestClient) -> None:
    fresh = client.get("/api/params/membership").json()["terms"]
    fresh_noises = client.get("/api/params/localiser").json()["noises"]
    _edit(client)
    defaults = client.get("/api/params/membership/defaults").json()
    assert defaults["type"] == "membership_defaults"
    assert defaults["terms"] == fresh
    assert client.get("/api/params/membership").json()["terms"] != fresh
    noises = client.get("/api/params/localiser/defaults").json()["noises"]
    assert noises == fresh_noises
    assert client.get("/api/params/localiser").json()["noises"]["position.r_rssi_db2"] == 9.0


def test_save_writes_a_set_to_the_data_folder_or_returns_it(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with make_client(tmp_path / "maps", data_dir=str(data)) as client:
        version = _edit(client)
        r = client.post("/api/params/save", json={"name": "wide-ce"}, headers=AUTH)
        assert r.status_code == 200, r.text
        out = r.json()
        path = data / PARAM_SETS_DIR / "wide-ce.json"
        assert out["path"] == str(path) and out["version"] == version
        assert json.loads(path.read_text(encoding="utf-8")) == out["params"]
        saved = read_snapshot(path)
        ce = saved.controllers["bbfh"].membership["goal_seeking"]["heading_error_deg"]["CE"]  # type: ignore[index]
        assert ce["params"] == [0.0, 40.0]
        assert saved.localiser_noises["position.r_rssi_db2"] == 9.0
        again = client.post("/api/params/save", json={"name": "wide-ce"}, headers=AUTH)
        assert again.status_code == 409 and "overwrite" in again.json()["detail"]
        body = {"name": "wide-ce", "overwrite": True}
        assert client.post("/api/params/save", json=body, headers=AUTH).status_code == 200
        for name in ("../escape", "", "a b", "x" * 65):
            bad = client.post("/api/params/save", json={"name": name}, headers=AUTH)
            assert bad.status_code == 422 and "name" in bad.json()["detail"], name
        assert client.post("/api/params/save", json={"name": "x"}).status_code == 401
    with make_client(tmp_path / "maps") as client:  # no data folder: a download only
        r = client.post("/api/params/save", json={"name": "mem"}, headers=AUTH)
        assert r.status_code == 200 and r.json()["path"] is None
        assert r.json()["params"]["format"] == "nfnav-params"


def _saved_set(tmp_path: Path, terms: object = WIDE_CE, rssi_db2: float = 9.0) -> Path:
    with make_client(tmp_path / "maps", data_dir=str(tmp_path / "data")) as client:
        _edit(client, terms, rssi_db2)
        r = client.post("/api/params/save", json={"name": "set"}, headers=AUTH)
        assert r.status_code == 200, r.text
        return Path(r.json()["path"])


def test_serve_params_file_applies_the_set_from_the_start(tmp_path: Path) -> None:
    path = _saved_set(tmp_path)
    with make_client(tmp_path / "maps2", params=str(path), localiser="on") as client:
        session = client.app.state.session  # type: ignore[attr-defined]
        ce = dict(session.local_navigator.behaviours.goal_seeking.inputs[0].terms)["CE"]
        assert ce.params == (0.0, 40.0)
        assert session.tuning.localiser_params.position.r_rssi_db2 == 9.0
        assert client.get("/api/params").json()["version"] == 2  # one version on top of 1
        assert client.post("/api/run/step", headers=AUTH).status_code == 200
    data = tmp_path / "data2"  # with a data folder the set is saved as the version it makes
    with make_client(tmp_path / "maps2", params=str(path), data_dir=str(data)):
        restored = read_snapshot(data / "params.json")
        assert restored.version == 2 and restored.localiser_noises["position.r_rssi_db2"] == 9.0
    # A bad term stops the start-up naming the file and the field.
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["controllers"]["bbfh"]["membership"]["goal_seeking"]["heading_error_deg"]["CE"][
        "params"
    ] = [0.0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ParamsFileError, match=r"bad\.json: terms\.goal_seeking.*params"):
        make_client(tmp_path / "maps3", params=str(bad))
    not_json = tmp_path / "not.json"
    not_json.write_text("{", encoding="utf-8")
    with pytest.raises(ParamsFileError, match=r"not\.json: not valid JSON"):
        make_client(tmp_path / "maps3", params=str(not_json))


def test_serve_params_flag_names_a_missing_file(tmp_path: Path, capsys) -> None:
    code = main(["serve", "--params", str(tmp_path / "nope.json"), "--no-3d", "--port", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "params" in err and "nope.json: no such file" in err


def test_apply_param_set_puts_the_terms_into_a_planned_navigator(tmp_path: Path) -> None:
    saved = read_snapshot(_saved_set(tmp_path))
    nav = make_controller("bbfh", load_robot("p3at"), "map")
    base = load_localiser_params(ONBOARD_LOCALISER_PARAMS)
    localiser = apply_param_set(nav, "bbfh", saved, base)
    inner = nav.inner  # type: ignore[attr-defined]
    ce = dict(inner.behaviours.goal_seeking.inputs[0].terms)["CE"]
    assert ce.params == (0.0, 40.0)
    assert localiser.position.r_rssi_db2 == 9.0 and base.position.r_rssi_db2 != 9.0


def _run(capsys, *args: str) -> tuple[int, dict[str, object], str]:
    code = main(["run", "--json", "--max-time", "25", *args])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else {}), out.err


def test_run_params_round_trip(tmp_path: Path, capsys) -> None:
    path = _saved_set(tmp_path, rssi_db2=0.5)
    common = ("--map", "u_trap", "--pose", "estimate", "--planner", "none", "--seed", "3")
    _, plain, _ = _run(capsys, *common)
    code, tuned, err = _run(capsys, *common, "--params", str(path))
    assert tuned["params_file"] == str(path), err
    # The saved terms and noises drive: another trajectory, another estimate error.
    assert tuned["steer_variation_rad"] != plain["steer_variation_rad"]
    assert tuned["pose_rmse_m"] != plain["pose_rmse_m"]
    code, _, err = _run(capsys, "--map", "u_trap", "--params", str(tmp_path / "missing.json"))
    assert code == 2 and "--params" in err and "no such file" in err
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["localiser_noises"]["position.q_diag"] = [1.0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc), encoding="utf-8")
    code, _, err = _run(capsys, "--map", "u_trap", "--params", str(bad))
    assert code == 2 and "bad.json" in err and "noises.position.q_diag" in err
    code, _, err = _run(capsys, "--map", "u_trap", "--controller", "vfh", "--params", str(path))
    assert "no settings for vfh" in err


def test_explain_carries_every_networks_inputs(client: TestClient) -> None:
    for _ in range(3):
        assert client.post("/api/run/step", headers=AUTH).status_code == 200
    explain = client.get("/api/state").json()["explain"]
    inputs = explain["inputs"]
    terms = client.get("/api/params/membership").json()["terms"]
    assert set(inputs) == set(terms)  # the five behaviours and the arbiter
    for net, by_input in terms.items():
        assert list(inputs[net]) == list(by_input), net  # the network's inputs, in order
    assert inputs["arbiter"]["heading_error_deg"] == explain["heading_error_deg"]
    assert inputs["obstacle_avoidance"]["north_force"] == explain["forces"]["north"]
