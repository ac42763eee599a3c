"""Parameter versions survive a restart when the server has a data folder
(``--data-dir``): the session restores them at start and every version bump saves them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.params_store import PARAMS_FILE, ParamsFileError, ParamsStore
from server.settings import load_settings
from server.tuning import Tuning
from tests.server.conftest import AUTH, make_client


def _tuning(client: TestClient) -> Tuning:
    return client.app.state.session.tuning  # type: ignore[attr-defined, no-any-return]


def test_versions_and_values_survive_a_restart(tmp_path: Path) -> None:
    data = tmp_path / "data"
    maps = tmp_path / "maps"
    with make_client(maps, localiser="on", data_dir=str(data)) as a:
        v = a.get("/api/params").json()["version"]
        body = {"version": v, "sim_noise": "mult:0.1", "nav": {"goal_tolerance_m": 0.45}}
        assert a.put("/api/params", json=body, headers=AUTH).status_code == 200
        edit = {"goal_seeking": {"heading_error_deg": {"CE": {"params": [0.0, 20.0]}}}}
        r = a.put("/api/params/membership", json={"version": v + 1, "terms": edit}, headers=AUTH)
        assert r.status_code == 200, r.text
        noises = {"version": v + 2, "noises": {"position.r_rssi_db2": 25.0}}
        assert a.put("/api/params/localiser", json=noises, headers=AUTH).status_code == 200
        before = (
            a.get("/api/params").json(),
            a.get("/api/params/membership").json(),
            a.get("/api/params/localiser").json(),
        )
    assert before[0]["version"] == v + 3
    assert (data / PARAMS_FILE).is_file()

    # The restart: a new app, the same folder.
    with make_client(maps, localiser="on", data_dir=str(data)) as b:
        tuning = _tuning(b)
        after = (
            b.get("/api/params").json(),
            b.get("/api/params/membership").json(),
            b.get("/api/params/localiser").json(),
        )
        assert after == before
        session = b.app.state.session  # type: ignore[attr-defined]
        assert session.noise_spec == "mult:0.1"
        ce = dict(session.local_navigator.behaviours.goal_seeking.inputs[0].terms)["CE"]
        assert ce.params == (0.0, 20.0)
        assert tuning.localiser_params.position.r_rssi_db2 == 25.0
        # The next edit continues from the restored version; a stale one is refused.
        stale = {"version": v, "nav": {"goal_tolerance_m": 0.5}}
        assert b.put("/api/params", json=stale, headers=AUTH).status_code == 409

    with make_client(maps) as fresh:  # no data folder: defaults, as before
        assert fresh.get("/api/params").json()["version"] == 1


def test_other_controllers_settings_are_kept_while_one_runs(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with make_client(tmp_path / "maps", data_dir=str(data)) as a:
        body = {"version": 1, "nav": {"goal_tolerance_m": 0.4}}
        assert a.put("/api/params", json=body, headers=AUTH).status_code == 200
    with make_client(tmp_path / "maps", controller="vfh", data_dir=str(data)) as b:
        assert b.get("/api/params").json()["version"] == 2
        # Saved while vfh runs: the bbfh section must stay in the file.
        assert b.put("/api/params", json={"version": 2}, headers=AUTH).status_code == 200
    saved = json.loads((data / PARAMS_FILE).read_text())
    assert saved["controllers"]["bbfh"]["nav"]["goal_tolerance_m"] == 0.4
    assert "vfh" in saved["controllers"]
    with make_client(tmp_path / "maps", data_dir=str(data)) as c:
        assert c.get("/api/params").json()["nav"]["goal_tolerance_m"] == 0.4


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{not json", ("not valid JSON", "delete it")),
        ('{"format": "other"}', ("format: must be 'nfnav-params'",)),
        (
            '{"format": "nfnav-params", "format_version": 1, "version": 0}',
            ("version: must be a whole number >= 1",),
        ),
        ("[" * 100_000, ("not valid JSON",)),
    ],
)
def test_an_unusable_parameter_file_stops_the_start_saying_why(
    tmp_path: Path, text: str, words: tuple[str, ...]
) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / PARAMS_FILE).write_text(text)
    with pytest.raises(ParamsFileError) as info:
        ParamsStore(data).load()
    message = str(info.value)
    assert str(data / PARAMS_FILE) in message
    for word in words:
        assert word in message
    assert (data / PARAMS_FILE).read_text() == text  # never overwritten


def test_a_saved_value_the_session_refuses_stops_the_start(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with make_client(tmp_path / "maps", data_dir=str(data)) as a:
        assert a.put("/api/params", json={"version": 1}, headers=AUTH).status_code == 200
    saved = json.loads((data / PARAMS_FILE).read_text())
    saved["controllers"]["bbfh"]["nav"]["goal_tolerance_m"] = -1.0
    (data / PARAMS_FILE).write_text(json.dumps(saved))
    with pytest.raises(ParamsFileError) as info:
        make_client(tmp_path / "maps", data_dir=str(data))
    assert "controllers.bbfh.nav.goal_tolerance_m" in str(info.value)


def test_the_data_folder_setting() -> None:
    assert load_settings({}, {}).data_dir is None
    assert load_settings({}, {"NFNAV_DATA_DIR": "/srv/nfnav"}).data_dir == Path("/srv/nfnav")
    flags = {"data_dir": "/tmp/here"}
    assert load_settings(flags, {"NFNAV_DATA_DIR": "/srv/nfnav"}).data_dir == Path("/tmp/here")
