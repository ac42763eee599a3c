"""The client's calibration, survey and tuning calls against a live ``nfnav serve``
(simulator, --speed max): the wizard's turn, the WiFi survey of a stepped run, the shipped
defaults and a saved parameter set, and the server's refusals as exceptions."""

from __future__ import annotations

import csv
import inspect
import io
import json
import time
import uuid
from pathlib import Path

import pytest

from client import Client, ConflictError, InvalidInputError
from client.models import CalibrationOut
from server.calibration import CalibrationStartIn


def calibration_when_done(nav: Client, timeout_s: float = 30.0) -> CalibrationOut:
    deadline = time.monotonic() + timeout_s
    while True:
        cal = nav.get_calibration()
        if cal.state != "collecting" or time.monotonic() > deadline:
            return cal
        time.sleep(0.05)


# -- the magnetometer calibration wizard ------------------------------------------------------
def test_calibration_start_get_and_cancel(nav: Client) -> None:
    idle = nav.get_calibration()
    assert idle.state != "collecting" and idle.type == "calibration"
    started = nav.start_calibration(turn_rate_deg_s=2.0, turns=3.0)  # far longer than the test
    assert started.state == "collecting" and started.drive
    assert nav.get_state().mode == "calibrate"
    with pytest.raises(ConflictError) as twice:
        nav.start_calibration()
    assert "cancel it first" in twice.value.detail
    assert nav.get_calibration().state == "collecting"
    cancelled = nav.cancel_calibration()
    assert cancelled.state == "cancelled"
    state = nav.get_state()
    assert state.mode == "stop" and "calibration cancelled" in state.stop_reason
    with pytest.raises(ConflictError):
        nav.cancel_calibration()
    with pytest.raises(ConflictError) as nothing:
        nav.accept_calibration()
    assert "finish a turn first" in nothing.value.detail
    with pytest.raises(InvalidInputError) as bad:
        nav.start_calibration(turns=0.5)
    assert bad.value.status_code == 422 and "turns" in str(bad.value.detail)


def test_a_driven_turn_is_fitted_and_accepted(nav: Client) -> None:
    nav.start_calibration(turn_rate_deg_s=30.0)
    cal = calibration_when_done(nav)
    assert cal.state == "fitted", cal.reason
    assert cal.fit is not None and cal.fit.passed and cal.progress == 1.0
    assert 0 < len(cal.readings_ut) <= 400
    accepted = nav.accept_calibration()
    assert accepted.flags.startswith("--hard-iron ") and " --soft-iron " in accepted.flags
    assert accepted.calibration.state == "accepted"
    assert nav.get_calibration().in_use_hard_iron_ut == accepted.hard_iron_ut


def test_the_client_defaults_are_the_servers() -> None:
    params = inspect.signature(Client.start_calibration).parameters
    for name, field in CalibrationStartIn.model_fields.items():
        assert params[name].default == field.default, name


# -- the WiFi survey ----------------------------------------------------------------------------
def test_survey_start_stop_get_heatmap_and_export(nav: Client, tmp_path: Path) -> None:
    with pytest.raises(ConflictError) as no_aps:
        nav.start_survey()  # cluttered has no access points
    assert "no access points" in no_aps.value.detail
    nav.load_map("autolab16")
    try:
        started = nav.start_survey()
        assert started.active and started.source == "sim" and started.n_samples == 0
        with pytest.raises(ConflictError):
            nav.start_survey()
        for _ in range(20):
            nav.step_run()
        assert nav.get_survey().n_samples > 0
    finally:
        if nav.get_survey().active:
            nav.stop_survey()
    survey = nav.get_survey()
    assert not survey.active and survey.map == "autolab16" and survey.saved
    assert sum(survey.counts.values()) == survey.n_samples
    heat = nav.get_survey_heatmap()
    assert heat.rows * heat.cols == len(heat.bound_m) and heat.candidate is None
    assert 0.0 < heat.mean_bound_m <= heat.max_bound_m
    suggestion = nav.get_survey_suggestion()
    assert suggestion.base_mean_bound_m == pytest.approx(heat.mean_bound_m)
    with_ap = nav.get_survey_heatmap((suggestion.x_m, suggestion.y_m))
    assert with_ap.candidate is not None and with_ap.candidate.x_m == suggestion.x_m
    assert with_ap.mean_bound_m == pytest.approx(suggestion.mean_bound_m)
    rows = list(csv.DictReader(io.StringIO(nav.export_survey("csv"))))
    assert len(rows) == survey.n_samples
    dest = tmp_path / "survey.json"
    doc = json.loads(nav.export_survey(dest=dest))
    assert doc["map"] == "autolab16" and len(doc["samples"]["rssi_dbm"]) == survey.n_samples
    assert json.loads(dest.read_text(encoding="utf-8")) == doc
    with pytest.raises(ConflictError):
        nav.stop_survey()


# -- tuning: the shipped defaults and a saved set --------------------------------------------
def test_membership_and_localiser_defaults(nav: Client) -> None:
    defaults = nav.get_membership_defaults()
    assert defaults.terms and all(by_var for by_var in defaults.terms.values())
    noises = nav.get_localiser_defaults()
    assert noises.noises and all(isinstance(v, float | list) for v in noises.noises.values())


def test_params_save(nav: Client) -> None:
    name = f"client-{uuid.uuid4().hex[:8]}"
    params = nav.update_params(sim_noise="mult:0.1")
    saved = nav.save_params(name)
    assert saved.name == name and saved.version == params.version
    assert saved.params["format"] == "nfnav-params" and saved.params["sim_noise"] == "mult:0.1"
    assert saved.path is not None and Path(saved.path).name == f"{name}.json"
    assert json.loads(Path(saved.path).read_text(encoding="utf-8")) == saved.params
    with pytest.raises(ConflictError) as again:
        nav.save_params(name)
    assert "overwrite" in again.value.detail
    assert nav.save_params(name, overwrite=True).path == saved.path
    with pytest.raises(InvalidInputError):
        nav.save_params("no spaces please")
    nav.update_params(sim_noise="none")
