"""The WiFi survey: fits from a simulated drive, the bound heat map, the AP suggestion."""

from __future__ import annotations

import csv
import io
import json
import math
import time

import numpy as np
import pytest

from core.bench.runner import default_maps_dir
from core.bench.survey_bench import DriveResult, drive_survey
from core.loc.coverage import bound_grid, candidate_ap, suggest_access_point
from core.loc.rssi import crlb_static_position
from core.loc.survey import (
    SurveyParams,
    SurveySample,
    fit_survey,
    survey_csv,
    survey_json,
    survey_params_from_dict,
    walls_crossed_many,
)
from core.maps import load_map
from core.maps.model import AccessPoint, Bounds, Map
from core.sim.sensors import RssiParams, SensorParams, walls_crossed

PLANTED_WALL_DB = 4.0


@pytest.fixture(scope="module")
def autolab() -> Map:
    return load_map(default_maps_dir() / "autolab16.json")


@pytest.fixture(scope="module")
def drive(autolab: Map) -> DriveResult:
    """Two minutes of simulated driving with walls that cost 4 dB each (seeded)."""
    rssi = RssiParams(rate_hz=SurveyParams().rssi_rate_hz, wall_attenuation_db=PLANTED_WALL_DB)
    return drive_survey(autolab, duration_s=120.0, seed=3, sensor_params=SensorParams(rssi=rssi))


def test_two_minute_drive_recovers_the_planted_models(autolab: Map, drive: DriveResult) -> None:
    assert drive.duration_s == pytest.approx(120.0, abs=0.2)
    fit = fit_survey(drive.samples, autolab.access_points, autolab.obstacles)
    planted = {a.name: a for a in autolab.access_points}
    assert sorted(a.name for a in fit.aps) == sorted(planted)
    for a in fit.aps:
        t = planted[a.name]
        assert abs(a.gamma - t.gamma) <= 0.1, a
        assert abs(a.p0_dbm - t.p0_dbm) <= 1.0, a
        assert abs(a.sigma_db - t.sigma_db) <= 0.3, a
        assert a.max_distance_m > 2.0 * a.min_distance_m  # the tour went near and far
    assert fit.wall_loss_db == pytest.approx(PLANTED_WALL_DB, abs=0.5)


def test_ignoring_the_walls_biases_the_fit(autolab: Map, drive: DriveResult) -> None:
    """The wall term matters: without it the 4 dB walls leak into P0 and γ."""
    fit = fit_survey(drive.samples, autolab.access_points, ())
    assert fit.wall_loss_db is None
    worst = max(abs(a.sigma_db - 3.0) for a in fit.aps)
    assert worst > 0.3


def test_vectorised_walls_agree_with_the_simulator(autolab: Map) -> None:
    rng = np.random.default_rng(7)
    b = autolab.bounds
    a = rng.uniform((b.xmin_m, b.ymin_m), (b.xmax_m, b.ymax_m), size=(300, 2))
    c = rng.uniform((b.xmin_m, b.ymin_m), (b.xmax_m, b.ymax_m), size=(300, 2))
    got = walls_crossed_many(autolab.obstacles, a, c)
    want = [walls_crossed(autolab.obstacles, tuple(p), tuple(q)) for p, q in zip(a, c, strict=True)]
    assert got.tolist() == want
    assert max(want) >= 2


def test_skips_unknown_and_sparse_access_points() -> None:
    ap = AccessPoint("a", 0.0, 0.0)
    rows = [
        SurveySample(i, 1.0 + i, 0.0, 0.0, "a", -25.0 - 20 * math.log10(1.0 + i)) for i in range(20)
    ]
    rows += [SurveySample(0.0, 1.0, 1.0, 0.0, "ghost", -40.0)] * 20
    rows += [SurveySample(0.0, 1.0, 1.0, 0.0, "b", -40.0)] * 2
    fit = fit_survey(rows, [ap, AccessPoint("b", 5.0, 5.0)])
    assert [a.name for a in fit.aps] == ["a"]
    assert fit.aps[0].p0_dbm == pytest.approx(-25.0)
    assert fit.aps[0].gamma == pytest.approx(2.0)
    reasons = dict(fit.skipped)
    assert "position is unknown" in reasons["ghost"]
    assert "fewer than" in reasons["b"]


HOSPITAL = Bounds(0.0, 0.0, 40.0, 18.0)
HOSPITAL_APS = (
    AccessPoint("ap1", 5.0, 3.0, -30.0, 2.2, 4.0),
    AccessPoint("ap2", 20.0, 15.0, -30.0, 2.5, 3.0),
    AccessPoint("ap3", 35.0, 3.0, -30.0, 2.0, 5.0),
)


def test_heat_map_is_the_localisers_bound() -> None:
    grid = bound_grid(HOSPITAL_APS, HOSPITAL)
    assert grid.shape == (36, 80)
    rng = np.random.default_rng(1)
    for _ in range(25):
        r, c = int(rng.integers(36)), int(rng.integers(80))
        centre = (0.25 + 0.5 * c, 0.25 + 0.5 * r)
        want = crlb_static_position(HOSPITAL_APS, None, centre)
        assert grid.bound_m[r, c] == pytest.approx(want, rel=1e-9)
    assert np.all(np.isfinite(grid.bound_m))
    assert grid.mean_bound_m == pytest.approx(float(np.minimum(grid.bound_m, 50.0).mean()))


def test_bound_grows_away_from_the_access_points() -> None:
    corner = (
        AccessPoint("a", 1.0, 1.0),
        AccessPoint("b", 4.0, 1.0),
        AccessPoint("c", 1.0, 4.0),
    )
    grid = bound_grid(corner, HOSPITAL)
    near = grid.bound_m[4, 4]  # (2.25, 2.25)
    far = grid.bound_m[-1, -1]  # (39.75, 17.75)
    assert far > 10.0 * near
    # Along the diagonal away from the cluster the bound keeps growing.
    diag = [grid.bound_m[r, int(r * 80 / 36)] for r in range(8, 36, 4)]
    assert diag == sorted(diag)


def test_one_access_point_leaves_the_position_unobservable() -> None:
    grid = bound_grid(HOSPITAL_APS[:1], HOSPITAL)
    assert np.all(np.isinf(grid.bound_m))
    assert grid.mean_bound_m == SurveyParams().max_bound_m


def test_heat_map_of_40_by_18_m_within_one_second() -> None:
    t0 = time.perf_counter()
    grid = bound_grid(HOSPITAL_APS, HOSPITAL)
    elapsed = time.perf_counter() - t0
    assert grid.bound_m.size == 2880
    assert elapsed <= 1.0


def test_suggestion_lowers_the_mean_bound_and_is_the_best_candidate() -> None:
    params = SurveyParams(candidate_cell_m=2.0)
    s = suggest_access_point(HOSPITAL_APS, HOSPITAL, params)
    base = bound_grid(HOSPITAL_APS, HOSPITAL, params)
    assert s.base_mean_bound_m == pytest.approx(base.mean_bound_m)
    assert s.mean_bound_m < 0.9 * base.mean_bound_m
    with_it = bound_grid((*HOSPITAL_APS, s.access_point), HOSPITAL, params)
    assert with_it.mean_bound_m == pytest.approx(s.mean_bound_m, rel=1e-9)
    # No other candidate of the grid does better (spot checks).
    rng = np.random.default_rng(2)
    for _ in range(15):
        x, y = 1.0 + 2.0 * int(rng.integers(20)), 1.0 + 2.0 * int(rng.integers(9))
        other = bound_grid(
            (*HOSPITAL_APS, candidate_ap(HOSPITAL_APS, x, y, params)), HOSPITAL, params
        )
        assert other.mean_bound_m >= s.mean_bound_m - 1e-9
    # The new AP takes the APs' mean model.
    assert s.access_point.gamma == pytest.approx(np.mean([a.gamma for a in HOSPITAL_APS]))


def test_exports(autolab: Map, drive: DriveResult) -> None:
    samples = drive.samples[:50]
    text = survey_csv(samples)
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == 50
    assert rows[0]["ap"] == samples[0].ap
    assert float(rows[0]["rssi_dbm"]) == pytest.approx(samples[0].rssi_dbm, abs=1e-3)
    fit = fit_survey(drive.samples, autolab.access_points, autolab.obstacles)
    doc = json.loads(json.dumps(survey_json(samples, fit, SurveyParams())))
    assert doc["n_samples"] == 50
    assert len(doc["samples"]["rssi_dbm"]) == 50
    assert {f["name"] for f in doc["fits"]} == {a.name for a in autolab.access_points}
    assert doc["wall_loss_db"] == pytest.approx(fit.wall_loss_db)


def test_params_are_data() -> None:
    p = survey_params_from_dict({"cell_m": 0.25, "n_samples": 4})
    assert p.cell_m == 0.25 and p.n_samples == 4
    with pytest.raises(ValueError, match=r"unknown field.*cel_m"):
        survey_params_from_dict({"cel_m": 1.0})
    with pytest.raises(ValueError, match="cell_m"):
        SurveyParams(cell_m=0.0)
