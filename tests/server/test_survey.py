"""The WiFi survey through the REST API on the simulator: start, drive a run, the fits come
back within their noise of the planted models, the heat map and the suggestion, the export,
the data store, and the refusals."""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.server.conftest import AUTH, make_client


@pytest.fixture
def autolab(tmp_path: Path) -> Iterator[TestClient]:
    with make_client(tmp_path, map="autolab16") as c:
        yield c


def _run_until(client: TestClient, pred: Any, timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        st: dict[str, Any] = client.get("/api/state").json()
        if pred(st) or time.monotonic() > deadline:
            assert pred(st), f"run stayed {st['run_state']}: {st.get('stop_reason')}"
            return st
        time.sleep(0.1)


def test_a_survey_of_a_run_recovers_the_planted_models(autolab: TestClient) -> None:
    r = autolab.post("/api/survey/start", headers=AUTH)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["active"] and out["source"] == "sim" and out["pose_source"] == "true"
    assert autolab.post("/api/survey/start", headers=AUTH).status_code == 409
    assert autolab.post("/api/run/start", headers=AUTH).status_code == 200
    _run_until(autolab, lambda st: st["run_state"] == "finished")
    r = autolab.post("/api/survey/stop", headers=AUTH)
    assert r.status_code == 200
    out = r.json()
    assert not out["active"] and out["saved"]
    assert out["n_samples"] > 1000
    truth = {a["name"]: a for a in out["truth"]["aps"]}
    assert out["truth"]["wall_loss_db"] == 0.0
    assert sorted(f["name"] for f in out["fits"]) == sorted(truth)
    for f in out["fits"]:
        t = truth[f["name"]]
        assert abs(f["gamma"] - t["gamma"]) <= 4.0 * f["gamma_se"], f
        assert abs(f["p0_dbm"] - t["p0_dbm"]) <= 4.0 * f["p0_se_db"], f
        assert abs(f["sigma_db"] - t["sigma_db"]) <= 0.3, f
    assert abs(out["wall_loss_db"]) <= 4.0 * out["wall_loss_se_db"]
    assert {p["name"] for p in out["plot"]} == set(truth)
    assert all(0 < len(p["distance_m"]) <= 300 for p in out["plot"])
    # Stopped: nothing more comes in, and a second stop is refused.
    assert autolab.get("/api/survey").json()["n_samples"] == out["n_samples"]
    assert autolab.post("/api/survey/stop", headers=AUTH).status_code == 409
    session = autolab.app.state.session  # type: ignore[attr-defined]
    saved = session.datastore.latest_survey("autolab16")
    assert saved is not None and saved.payload["n_samples"] == out["n_samples"]

    heat = autolab.get("/api/survey/heatmap").json()
    assert heat["rows"] * heat["cols"] == len(heat["bound_m"]) == 32 * 32
    assert {a["name"] for a in heat["aps"]} == set(truth)
    centre = heat["bound_m"][16 * 32 + 16]
    assert 0.0 < centre < heat["max_bound_m"]
    sug = autolab.get("/api/survey/suggest").json()
    assert sug["base_mean_bound_m"] == pytest.approx(heat["mean_bound_m"])
    assert sug["mean_bound_m"] < sug["base_mean_bound_m"]
    # The server's own number for the suggested AP is the heat map with that candidate.
    q = {"candidate_x_m": sug["x_m"], "candidate_y_m": sug["y_m"]}
    with_ap = autolab.get("/api/survey/heatmap", params=q).json()
    assert with_ap["candidate"]["x_m"] == sug["x_m"]
    assert with_ap["mean_bound_m"] == pytest.approx(sug["mean_bound_m"])

    r = autolab.get("/api/survey/export", params={"format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert len(rows) == out["n_samples"]
    doc = autolab.get("/api/survey/export").json()
    assert doc["type"] == "nfnav.survey" and doc["map"] == "autolab16"
    assert len(doc["samples"]["rssi_dbm"]) == out["n_samples"]


def test_refusals(client: TestClient, autolab: TestClient) -> None:
    # The default map (cluttered) has no access points.
    r = client.post("/api/survey/start", headers=AUTH)
    assert r.status_code == 409 and "no access points" in r.json()["detail"]
    assert client.post("/api/survey/start").status_code == 401
    assert client.post("/api/survey/stop", headers=AUTH).status_code == 409
    r = autolab.get("/api/survey/heatmap", params={"candidate_x_m": 1.0})
    assert r.status_code == 422 and "candidate_y_m" in r.json()["detail"]
    r = autolab.get("/api/survey/heatmap", params={"candidate_x_m": 100.0, "candidate_y_m": 0})
    assert r.status_code == 422 and "outside the map" in r.json()["detail"]
    assert autolab.get("/api/survey/export", params={"format": "xml"}).status_code == 422
    # Before any survey the heat map plans with the map's models.
    heat = autolab.get("/api/survey/heatmap").json()
    assert heat["mean_bound_m"] > 0.0 and len(heat["aps"]) == 4
    empty = autolab.get("/api/survey").json()
    assert empty["n_samples"] == 0 and empty["fits"] == [] and not empty["active"]
