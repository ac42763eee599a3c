"""Hard-iron and accelerometer calibration: planted parameters come back, bad data is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.loc.calibration import (
    HardIronFitParams,
    accel_bias_scale,
    fit_hard_iron,
    fit_hard_iron_planar,
)
from core.loc.errors import CalibrationError

FIELD_UT = 25.1797
OFFSET_UT = np.array([0.0981, -1.5143, 1.1018])  # the thesis's fit (4.10-4.12)


def _readings(n: int, rng: np.random.Generator, noise_ut: float = 0.3) -> np.ndarray:
    """Field seen by a sensor turned through n random orientations, plus offset and noise."""
    field_ned = FIELD_UT * np.array([math.cos(-0.02), 0.0, math.sin(-0.02)])
    rotations = Rotation.random(n, random_state=rng).as_matrix()
    body = np.einsum("nij,j->ni", rotations, field_ned)
    out: np.ndarray = body + OFFSET_UT + noise_ut * rng.standard_normal((n, 3))
    return out


def test_hard_iron_fit_recovers_planted_offset_and_field() -> None:
    rng = np.random.default_rng(7)
    cal = fit_hard_iron(_readings(200, rng))
    np.testing.assert_allclose(cal.offset_ut, OFFSET_UT, atol=0.1)
    assert cal.field_ut == pytest.approx(FIELD_UT, abs=0.1)
    assert 0.1 < cal.rms_error_ut < 0.5  # about the noise put in
    assert cal.n_samples == 200
    corrected = cal.apply(_readings(5, rng, noise_ut=0.0))
    np.testing.assert_allclose(np.linalg.norm(corrected, axis=1), FIELD_UT, atol=0.2)


def test_hard_iron_fit_is_exact_on_noise_free_data_with_eleven_samples() -> None:
    # The thesis used 11 samples.
    cal = fit_hard_iron(_readings(11, np.random.default_rng(8), noise_ut=0.0))
    np.testing.assert_allclose(cal.offset_ut, OFFSET_UT, atol=1e-9)
    assert cal.field_ut == pytest.approx(FIELD_UT, abs=1e-9)
    assert cal.rms_error_ut < 1e-9


def test_hard_iron_fit_refuses_too_few_samples() -> None:
    with pytest.raises(CalibrationError, match="at least 8 samples"):
        fit_hard_iron(_readings(5, np.random.default_rng(9)))


def test_hard_iron_fit_refuses_samples_turned_in_one_plane_only() -> None:
    # Turning about the vertical only: readings lie on a circle, the sphere is undetermined.
    angles = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    flat = np.column_stack([20 * np.cos(angles), 20 * np.sin(angles), np.full(40, 5.0)])
    with pytest.raises(CalibrationError, match="three dimensions"):
        fit_hard_iron(flat + OFFSET_UT)


def test_hard_iron_fit_refuses_a_poor_fit() -> None:
    rng = np.random.default_rng(10)
    disturbed = _readings(100, rng) + rng.uniform(-8.0, 8.0, size=(100, 3))
    with pytest.raises(CalibrationError, match="exceeds"):
        fit_hard_iron(disturbed)
    # The same data passes with a looser threshold, and reports the error it has.
    loose = fit_hard_iron(disturbed, HardIronFitParams(max_rms_error_ut=50.0))
    assert loose.rms_error_ut > 2.5


def test_hard_iron_fit_refuses_malformed_input() -> None:
    with pytest.raises(CalibrationError, match=r"\(n, 3\)"):
        fit_hard_iron(np.zeros((10, 2)))
    bad = _readings(20, np.random.default_rng(11))
    bad[3, 1] = np.nan
    with pytest.raises(CalibrationError, match="NaN"):
        fit_hard_iron(bad)


def test_accelerometer_scale_factor_of_the_thesis() -> None:
    # Thesis 4.2.1: z_down = 9.7882, z_up = -9.864 give S_a of about 0.002.
    cal = accel_bias_scale(z_up_mps2=-9.864, z_down_mps2=9.7882)
    assert cal.scale_factor == pytest.approx(0.002, abs=1e-4)
    assert cal.bias_mps2 == pytest.approx((9.7882 - 9.864) / 2)


def test_accelerometer_calibration_recovers_planted_bias_and_scale() -> None:
    g, bias, scale = 9.80665, 0.12, 0.015
    up, down = -g * (1 + scale) + bias, g * (1 + scale) + bias
    cal = accel_bias_scale(up, down, g)
    assert cal.bias_mps2 == pytest.approx(bias)
    assert cal.scale_factor == pytest.approx(scale)
    assert cal.apply(down) == pytest.approx(g)
    assert cal.apply(up) == pytest.approx(-g)
    with pytest.raises(CalibrationError, match="swapped"):
        accel_bias_scale(down, up, g)


def _turning(n: int, turn_rad: float, rng: np.random.Generator) -> np.ndarray:
    """A level sensor turned about the vertical through ``turn_rad``: readings on a circle."""
    dip = 0.6
    yaw = np.linspace(0.0, turn_rad, n)
    h = FIELD_UT * math.cos(dip)
    body = np.column_stack(
        [h * np.cos(yaw), -h * np.sin(yaw), np.full(n, FIELD_UT * math.sin(dip))]
    )
    out: np.ndarray = body + OFFSET_UT + 0.3 * rng.standard_normal((n, 3))
    return out


def test_planar_fit_recovers_the_horizontal_offset_from_one_turn() -> None:
    rng = np.random.default_rng(3)
    samples = _turning(300, 2.0 * math.pi, rng)
    with pytest.raises(CalibrationError, match="three dimensions"):
        fit_hard_iron(samples)  # the sphere fit cannot use a ground robot's turn
    cal = fit_hard_iron_planar(samples)
    np.testing.assert_allclose(cal.offset_ut[:2], OFFSET_UT[:2], atol=0.1)
    assert cal.offset_ut[2] == 0.0  # not observable from a level turn
    assert cal.field_ut == pytest.approx(FIELD_UT * math.cos(0.6), abs=0.1)
    assert cal.rms_error_ut < 0.5


def test_planar_fit_refuses_a_short_turn_and_a_disturbed_one() -> None:
    rng = np.random.default_rng(4)
    with pytest.raises(CalibrationError, match="turn the robot further"):
        fit_hard_iron_planar(_turning(200, math.pi, rng))
    disturbed = _turning(200, 2.0 * math.pi, rng)
    disturbed[:100, :2] += 8.0  # a steel cabinet during half the turn
    with pytest.raises(CalibrationError, match="away from metal"):
        fit_hard_iron_planar(disturbed)
