"""The thesis's simulation A.3: generator properties and the circle case's accuracy."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core.loc.errors import ConfigurationError
from core.loc.position import FilterKind
from core.loc.position_model import PositionFilterParams, encoder_measurement
from core.loc.synthetic import (
    SyntheticConfig,
    generate,
    position_cases,
    position_errors,
    run_position_case,
)


def test_same_seed_same_data_other_seed_other_data() -> None:
    a = generate(SyntheticConfig(), np.random.default_rng(3))
    b = generate(SyntheticConfig(), np.random.default_rng(3))
    c = generate(SyntheticConfig(), np.random.default_rng(4))
    np.testing.assert_array_equal(a.rssi_dbm, b.rssi_dbm)
    np.testing.assert_array_equal(a.encoder_z_mps, b.encoder_z_mps)
    assert not np.allclose(a.rssi_dbm, c.rssi_dbm)


def test_truth_is_the_thesis_circle() -> None:
    run = generate(SyntheticConfig(), np.random.default_rng(0))
    assert run.n == 1001 and run.time_s[-1] == pytest.approx(50.0)
    radius = np.hypot(run.truth_xy_m[:, 0] - 5.0, run.truth_xy_m[:, 1] - 5.0)
    np.testing.assert_allclose(radius, 5.0)
    np.testing.assert_allclose(run.truth_xy_m[0], [5.0, 10.0])  # x = 5 sin 0 + 5, y = 5 cos 0 + 5
    speed = np.hypot(run.truth_velocity_mps[:, 0], run.truth_velocity_mps[:, 1])
    np.testing.assert_allclose(speed, 10 * math.pi * 0.05)
    assert run.truth_heading_rad[0] == pytest.approx(0.0)  # heading east at the top
    # Clockwise: a quarter period later (5 s) it is at the east side heading south.
    np.testing.assert_allclose(run.truth_xy_m[100], [10.0, 5.0], atol=1e-9)
    assert run.truth_heading_rad[100] == pytest.approx(-math.pi / 2)


def test_noise_series_are_standardised_as_in_the_listing() -> None:
    run = generate(SyntheticConfig(), np.random.default_rng(1))
    heading_noise = run.heading_rad - run.truth_heading_rad
    assert abs(heading_noise.mean()) < 1e-12
    assert heading_noise.std(ddof=1) == pytest.approx(0.05)
    raw = generate(SyntheticConfig(standardise_noise=False), np.random.default_rng(1))
    assert abs((raw.heading_rad - raw.truth_heading_rad).mean()) > 1e-6


def test_encoders_count_ticks_of_two_thousand_pulses_per_turn() -> None:
    cfg = SyntheticConfig()
    run = generate(cfg, np.random.default_rng(2))
    tick_speed = cfg.wheel_radius_m * 2 * math.pi / 2000 / cfg.dt_s
    counts = run.wheel_mps / tick_speed
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    speed = 10 * math.pi * 0.05
    # The quantised forward speed is within one tick of the true one, unbiased on average.
    forward = run.wheel_mps.mean(axis=1)
    assert np.max(np.abs(forward[1:] - speed)) <= tick_speed
    assert abs(forward[1:].mean() - speed) < 0.01 * tick_speed
    # Turning clockwise, the right wheel is the inner, slower one.
    assert run.wheel_mps[10:, 1].mean() < run.wheel_mps[10:, 0].mean()


def test_encoder_velocities_follow_the_filters_measurement_model() -> None:
    quiet = SyntheticConfig(velocity_noise_mps=0.0, encoder_pulses_per_rev=10**9)
    run = generate(quiet, np.random.default_rng(3))
    for k in (0, 333, 777):
        state = np.array([0, 0, *run.truth_velocity_mps[k], 0, 0])
        expected = encoder_measurement(state, float(run.heading_rad[k]))
        np.testing.assert_allclose(run.encoder_z_mps[k], expected, atol=1e-6)
    # Rotated by the measured heading (the listing), the lateral velocity is about
    # -|v| x heading error: std 1.57 m/s x 0.05 rad.
    assert float(np.std(run.encoder_z_mps[:, 0])) == pytest.approx(1.5708 * 0.05, rel=0.05)
    # Rotated by the true heading (real encoders), it is zero for a robot that does not slip.
    real = generate(replace(quiet, encoder_frame="true_heading"), np.random.default_rng(3))
    assert float(np.max(np.abs(real.encoder_z_mps[:, 0]))) < 1e-9


def test_static_case_stands_still() -> None:
    run = generate(SyntheticConfig(static_xy_m=(5.0, 5.0)), np.random.default_rng(4))
    np.testing.assert_array_equal(run.truth_xy_m, np.tile([5.0, 5.0], (run.n, 1)))
    np.testing.assert_array_equal(run.wheel_mps, 0.0)
    assert float(np.abs(run.encoder_z_mps).mean()) < 0.06


def test_position_errors_formulas() -> None:
    t = np.arange(5, dtype=np.float64)
    truth = np.zeros((5, 2))
    est = np.array([[3.0, 0.0], [2.0, 0.0], [0.5, 0.0], [-0.5, 0.0], [0.25, 0.0]])
    m = position_errors(truth, est, t)
    assert m["x_rmse_m"] == pytest.approx(math.sqrt((9 + 4 + 0.25 + 0.25 + 0.0625) / 5))
    assert m["x_mae_m"] == pytest.approx((3 + 2 + 0.5 + 0.5 + 0.25) / 5)
    assert m["x_sqrt_mean_abs_m"] == pytest.approx(math.sqrt((3 + 2 + 0.5 + 0.5 + 0.25) / 5))
    assert m["y_rmse_m"] == 0.0
    assert m["settle_time_s"] == 2.0  # below 1 m from t = 2 s on
    late = position_errors(truth, est[::-1], t)
    assert late["settle_time_s"] is None


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_thesis_circle_reaches_sub_metre_accuracy(kind: FilterKind) -> None:
    result = run_position_case("circle", kind, seed=0)
    # Measured: 2D RMSE 0.82 m (EKF and UKF), settled (< 1 m for good) after 6.5 s.
    rmse = result["rmse_2d_m"]
    assert isinstance(rmse, float) and rmse < 1.0
    settle = result["settle_time_s"]
    assert isinstance(settle, float) and settle < 15.0
    assert result["gated_rssi"] == 0
    thesis = result["thesis"]
    assert isinstance(thesis, dict) and thesis["x_sqrt_mean_abs_m"] == 0.4491


def test_cases_and_unknown_case() -> None:
    assert set(position_cases()) == {
        "circle",
        "circle_heading_noise",
        "static",
        "circle_far_start",
        "circle_static_init",
    }
    with pytest.raises(ConfigurationError, match="choose one of"):
        run_position_case("square")


def test_real_encoders_need_an_encoder_r_that_covers_the_heading_error() -> None:
    # With encoders in the true body frame, a heading error δψ shows as a lateral velocity of
    # |v| δψ (0.08 m/s here). The thesis's R = 1e-4 (m/s)² then makes "standing still with a
    # forward bias" the better explanation of the encoders and the estimate falls apart; an R
    # that covers the error keeps it sub-metre.
    thesis_r = run_position_case("circle", "ekf", seed=0, encoder_frame="true_heading")
    consistent = run_position_case(
        "circle",
        "ekf",
        seed=0,
        params=PositionFilterParams(r_encoder_diag=(1e-2, 1e-2)),
        encoder_frame="true_heading",
    )
    assert isinstance(thesis_r["rmse_2d_m"], float) and thesis_r["rmse_2d_m"] > 3.0
    assert isinstance(consistent["rmse_2d_m"], float) and consistent["rmse_2d_m"] < 1.0


def test_a_least_squares_static_fix_beats_the_thesis_static_phase() -> None:
    # Plain noise: the listing's exact-moment noise would make any average noise-free.
    thesis = run_position_case("circle_static_init", "ekf", seed=1, standardise_noise=False)
    fix = run_position_case(
        "circle_static_init",
        "ekf",
        seed=1,
        static_method="least_squares",
        standardise_noise=False,
    )
    assert fix["static_method"] == "least_squares" and fix["standardise_noise"] is False
    thesis_xy, fix_xy = thesis["static_estimate_xy_m"], fix["static_estimate_xy_m"]
    assert isinstance(thesis_xy, tuple) and isinstance(fix_xy, tuple)
    assert math.dist(fix_xy, (5.0, 10.0)) < 1.0 < math.dist(thesis_xy, (5.0, 10.0))
    assert isinstance(fix["rmse_2d_m"], float) and isinstance(thesis["rmse_2d_m"], float)
    assert fix["rmse_2d_m"] < thesis["rmse_2d_m"]
