"""Log-distance RSSI model: fit, gradient, and the Cramér-Rao bound of a static fix."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.loc.errors import CalibrationError
from core.loc.position import stationary_fix
from core.loc.rssi import (
    crlb_static_position,
    fit_log_distance,
    rssi_expected_dbm,
    rssi_gradient,
)
from core.loc.synthetic import thesis_access_points
from core.maps.model import AccessPoint


def test_model_value_at_one_and_ten_metres() -> None:
    ap = AccessPoint("a", 0.0, 0.0, p0_dbm=-25.0, gamma=2.0)
    assert rssi_expected_dbm(ap, 1.0, 0.0) == pytest.approx(-25.0)
    assert rssi_expected_dbm(ap, 0.0, 10.0) == pytest.approx(-45.0)
    assert rssi_expected_dbm(ap, 0.0, 0.0) == pytest.approx(-25.0 + 20.0)  # floored at 0.1 m


def test_gradient_matches_finite_differences() -> None:
    ap = AccessPoint("a", -15.0, 15.0, p0_dbm=-30.0, gamma=2.7)
    x, y, h = 3.0, -4.0, 1e-6
    gx, gy = rssi_gradient(ap, x, y)
    assert gx == pytest.approx(
        (rssi_expected_dbm(ap, x + h, y) - rssi_expected_dbm(ap, x - h, y)) / (2 * h), rel=1e-6
    )
    assert gy == pytest.approx(
        (rssi_expected_dbm(ap, x, y + h) - rssi_expected_dbm(ap, x, y - h)) / (2 * h), rel=1e-6
    )


def test_fit_recovers_planted_parameters() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-20.0, 20.0, size=(400, 2))
    ap_xy = (2.0, -3.0)
    d = np.hypot(points[:, 0] - ap_xy[0], points[:, 1] - ap_xy[1])
    z = -31.0 - 10 * 2.4 * np.log10(d) + rng.normal(0.0, 3.0, size=400)
    fit = fit_log_distance(points, z, ap_xy)
    assert fit.p0_dbm == pytest.approx(-31.0, abs=1.0)
    assert fit.gamma == pytest.approx(2.4, abs=0.1)
    assert fit.sigma_db == pytest.approx(3.0, abs=0.3)
    ap = fit.access_point("lab", *ap_xy)
    assert (ap.p0_dbm, ap.gamma, ap.sigma_db) == (fit.p0_dbm, fit.gamma, fit.sigma_db)


def test_fit_refuses_degenerate_data() -> None:
    with pytest.raises(CalibrationError, match="at least 3"):
        fit_log_distance(np.zeros((2, 2)) + 1.0, np.zeros(2), (0.0, 0.0))
    ring = np.column_stack([np.cos(np.arange(10.0)), np.sin(np.arange(10.0))]) * 5.0
    with pytest.raises(CalibrationError, match="same distance"):
        fit_log_distance(ring, np.full(10, -40.0), (0.0, 0.0))


def test_crlb_of_the_thesis_setup() -> None:
    aps = thesis_access_points()
    one = crlb_static_position(aps, 3.0, (5.0, 5.0))
    # By hand: |g_i| = (10 γ / ln 10) / d_i = 8.686 / d_i dB/m for d = 28.3, 22.4, 22.4, 14.1 m,
    # J = Σ g gᵀ / 9 = [[0.04298, 0.01280], [0.01280, 0.04298]], sqrt(trace J⁻¹) = 7.147 m.
    assert one == pytest.approx(7.147, rel=1e-3)
    # Independent samples: the bound falls as 1/sqrt(n).
    assert crlb_static_position(aps, 3.0, (5.0, 5.0), n_samples=100) == pytest.approx(one / 10)
    # Far outside the square of APs the bound grows.
    assert crlb_static_position(aps, 3.0, (40.0, 40.0)) > one
    # Each AP's own σ is used when sigma_db is None (here 3 dB, the same).
    assert crlb_static_position(aps, None, (5.0, 5.0)) == pytest.approx(one)


def test_crlb_is_infinite_when_unobservable() -> None:
    ap = AccessPoint("only", 0.0, 0.0)
    assert math.isinf(crlb_static_position([ap], 3.0, (4.0, 1.0)))


def test_stationary_fix_attains_the_crlb() -> None:
    # Monte Carlo: the least-squares fix from n averaged readings per AP is efficient here.
    aps = thesis_access_points()
    truth = (5.0, 5.0)
    n, trials = 200, 200
    rng = np.random.default_rng(12)
    errors = []
    for _ in range(trials):
        readings = {
            ap.name: list(rssi_expected_dbm(ap, *truth) + rng.normal(0.0, 3.0, size=n))
            for ap in aps
        }
        xy, _ = stationary_fix(aps, readings, (0.0, 0.0))
        errors.append(math.hypot(xy[0] - truth[0], xy[1] - truth[1]))
    rms = math.sqrt(float(np.mean(np.square(errors))))
    bound = crlb_static_position(aps, 3.0, truth, n_samples=n)
    assert bound * 0.8 < rms < bound * 1.25
