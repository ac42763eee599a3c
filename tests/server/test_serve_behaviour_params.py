"""``nfnav serve --behaviour-params NAME=FILE``: a real ``nfnav serve`` drives on the file
from the start and switches it live through the Python client; a file that does not fit
stops the start-up with exit status 2 and a message naming the flag, the file and what is
wrong, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main
from client import Client
from core.fuzzy import load_network
from server.settings import SettingsError, load_settings
from tests.client.live_server import live_server
from tests.server.learned_networks import document, learned_file


def test_the_flag_round_trip_through_a_real_console(tmp_path: Path) -> None:
    path = learned_file(tmp_path / "gs_learned.json")
    extra = ("--behaviour-params", f"goal_seeking={path}")
    with (
        live_server(tmp_path / "maps", *extra) as server,
        Client(server.url, token=server.token, client_id="tester") as nav,
    ):
        assert any(
            "behaviour networks from files: goal_seeking=gs_learned.json" in line
            for line in server.log
        )
        listed = nav.list_behaviours()
        gs = next(b for b in listed.behaviours if b.name == "goal_seeking")
        assert gs.active == "gs_learned.json" and gs.in_use
        learned = next(s for s in gs.sets if s.name == "gs_learned.json")
        assert learned.origin == "command-line" and learned.fit is not None
        assert learned.fit.held_out.after == [2.5]
        assert learned.version == load_network(path).version
        others = [b for b in listed.behaviours if b.name != "goal_seeking"]
        assert all(b.active == "hand-tuned" and len(b.sets) == 1 for b in others)
        # Switched live, and a second file loaded into the running console.
        assert nav.use_behaviour("goal_seeking", "hand-tuned").active == "hand-tuned"
        doc = document("wall_following_left")
        loaded = nav.load_behaviour_set("wall_following_left", doc, file="wf.json")
        assert [s.name for s in loaded.sets] == ["hand-tuned", "wf.json"]
        assert nav.use_behaviour("wall_following_left", "wf.json").active == "wf.json"
        assert nav.get_behaviour("goal_seeking").active == "hand-tuned"


def _serve(capsys: pytest.CaptureFixture[str], *spec: str) -> tuple[int, str]:
    argv = ["serve", "--port", "0", "--no-3d"]
    for item in spec:
        argv += ["--behaviour-params", item]
    code = main(argv)
    return code, capsys.readouterr().err


def test_bad_files_stop_the_start_up_naming_flag_file_and_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    not_json = tmp_path / "notes.json"
    not_json.write_text("turn left a bit\n")
    broken = tmp_path / "broken.json"
    doc = document()
    doc["rules"][0]["if"] = {"heading_error_deg": "XX"}
    broken.write_text(json.dumps(doc))
    bad_fit = tmp_path / "bad_fit.json"
    doc = document()
    doc["fit"]["rmse"]["train"]["after"] = [-1.0]
    bad_fit.write_text(json.dumps(doc))
    wall = learned_file(tmp_path / "wf.json", "wall_following_left")
    cases = [
        (f"goal_seeking={tmp_path / 'missing.json'}", "no such file"),
        ("dance=x.json", "unknown network 'dance'"),
        ("goal_seeking", "expected NAME=FILE"),
        (f"goal_seeking={not_json}", f"goal_seeking={not_json}: not valid JSON"),
        (f"goal_seeking={broken}", f"goal_seeking={broken}: rules[0].if: unknown term 'XX'"),
        (f"goal_seeking={bad_fit}", "fit.rmse.train.after[0]: an RMSE is >= 0"),
        (f"goal_seeking={wall}", "goal_seeking needs inputs ['heading_error_deg']"),
    ]
    for spec, message in cases:
        code, err = _serve(capsys, spec)
        assert code == 2, (spec, err)
        assert err.startswith("nfnav: error: --behaviour-params"), err
        assert message in err, err
        assert "Traceback" not in err
    gs = learned_file(tmp_path / "gs.json")
    code, err = _serve(capsys, f"goal_seeking={gs}", f"goal_seeking={gs}")
    assert code == 2 and "given twice" in err


def test_the_environment_twin_and_its_errors(tmp_path: Path) -> None:
    path = learned_file(tmp_path / "gs.json")
    settings = load_settings({}, {"NFNAV_BEHAVIOUR_PARAMS": f"goal_seeking={path}"})
    assert settings.behaviour_params == (("goal_seeking", path),)
    assert settings.behaviour_params_label == "NFNAV_BEHAVIOUR_PARAMS"
    wall = learned_file(tmp_path / "wf.json", "wall_following_left")
    flags = {"behaviour_params": [f"wall_following_left={wall}"]}
    settings = load_settings(flags, {"NFNAV_BEHAVIOUR_PARAMS": "x=y"})  # a flag wins
    assert settings.behaviour_params == (("wall_following_left", wall),)
    assert settings.behaviour_params_label == "--behaviour-params"
    with pytest.raises(SettingsError, match=r"^NFNAV_BEHAVIOUR_PARAMS 'x=y': unknown network"):
        load_settings({}, {"NFNAV_BEHAVIOUR_PARAMS": "x=y"})
