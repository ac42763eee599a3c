"""Magnetometer hard and soft iron: the planted values come back from one simulated turn
(the targets: hard iron within 0.5 µT, soft-iron axes within 2 %), the 3D fit over
the sphere, and every refusal says why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.bench.calibration_bench import CASES, run_cases, simulated_turn, sphere_readings
from core.bench.calibration_bench import main as calibration_bench_main
from core.loc.mag_calibration import (
    IDENTITY3,
    MagCorrection,
    MagFitParams,
    MagFitRefused,
    fit_magnetometer,
    fit_soft_iron_3d,
    fit_soft_iron_planar,
    inverse_soft_iron,
    parse_soft_iron,
    soft_iron_flag,
)
from core.robots import load_robot
from core.sim.sensors import (
    ImuParams,
    SensorParams,
    SensorSuite,
    TrueMotion,
    sensor_params_from_dict,
)
from core.types import Pose2D

Mat = tuple[tuple[float, float, float], ...]


def planted(a: float, b: float, c: float) -> Mat:
    """A symmetric horizontal distortion [[a, b], [b, c]] in a 3×3."""
    return ((a, b, 0.0), (b, c, 0.0), (0.0, 0.0, 1.0))


def one_turn(
    hard: tuple[float, float, float], soft: Mat, seed: int, turns: float = 1.1
) -> tuple[np.ndarray, ImuParams]:
    """The simulator's magnetometer (50 Hz, the thesis phone's noise) over a turn in place."""
    return simulated_turn(hard, soft, seed, turns)  # type: ignore[arg-type]


def horizontal_field_ut(imu: ImuParams) -> float:
    return imu.field_ut * math.cos(imu.dip_rad)


@pytest.mark.parametrize(
    ("hard", "soft", "seed"),
    [
        ((7.5, -4.2, 1.1), planted(1.10, 0.06, 0.90), 1),
        ((-12.0, 3.0, -2.0), planted(0.93, -0.04, 1.07), 2),
        ((0.0981, -1.5143, 1.1018), IDENTITY3, 3),
        ((20.0, 15.0, 0.0), planted(1.15, 0.10, 0.88), 4),
    ],
)
def test_planted_hard_and_soft_iron_come_back_from_one_turn(
    hard: tuple[float, float, float], soft: Mat, seed: int
) -> None:
    m, imu = one_turn(hard, soft, seed)
    fit = fit_soft_iron_planar(m)
    assert fit.kind == "planar" and fit.n_samples == len(m)
    # Hard iron within 0.5 µT (V_z is not observable from a turn about the vertical).
    assert math.hypot(fit.hard_iron_ut[0] - hard[0], fit.hard_iron_ut[1] - hard[1]) < 0.5
    assert fit.hard_iron_ut[2] == 0.0
    # The soft-iron axes within 2 %: the ellipse's semi-axes are B_h times S's eigenvalues.
    s_xy = np.array(soft)[:2, :2]
    eig = np.linalg.eigvalsh(s_xy)
    expected = horizontal_field_ut(imu) * eig[::-1]
    assert np.all(np.abs(np.array(fit.semi_axes_ut) / expected - 1.0) < 0.02)
    # ... and W undoes S up to its scale: W⁻¹ = S / sqrt(det S) within 2 % of its norm.
    w = np.array(fit.soft_iron)
    assert np.allclose(w[2], [0.0, 0.0, 1.0]) and np.allclose(w[:2, 2], 0.0)
    distortion = np.linalg.inv(w[:2, :2])
    normalised = s_xy / math.sqrt(np.linalg.det(s_xy))
    assert np.abs(distortion - normalised).max() < 0.02
    assert fit.turn_rad >= 2.0 * math.pi and fit.rms_error_ut < 1.0
    # The corrected readings lie on a circle.
    corrected = np.array([fit.correction.apply(r) for r in m])[:, :2]
    radii = np.linalg.norm(corrected, axis=1)
    assert abs(radii.mean() - fit.field_ut) < 0.1 and radii.std() < 1.0
    assert fit_magnetometer(m).kind == "planar"  # a turn about the vertical is planar


def test_the_3d_fit_recovers_hard_and_soft_iron_over_the_sphere() -> None:
    hard = (10.0, -6.0, 4.0)
    soft = np.array([[1.08, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 1.02]])
    m = sphere_readings(hard, soft, 1500, seed=5)
    fit = fit_magnetometer(m)
    assert fit.kind == "3d"
    assert np.linalg.norm(np.array(fit.hard_iron_ut) - hard) < 0.5
    normalised = soft / np.cbrt(np.linalg.det(soft))
    assert np.abs(np.linalg.inv(np.array(fit.soft_iron)) - normalised).max() < 0.02
    assert abs(np.linalg.det(np.array(fit.soft_iron)) - 1.0) < 1e-9
    eig = np.sort(np.linalg.eigvalsh(soft))[::-1] * 48.0
    assert np.all(np.abs(np.array(fit.semi_axes_ut) / eig - 1.0) < 0.02)


def test_the_3d_fit_refuses_readings_that_miss_part_of_the_sphere() -> None:
    m = sphere_readings((1.0, 2.0, 3.0), np.eye(3), 1500, seed=6)
    upper = m[m[:, 2] - 3.0 > 5.0]  # only the attitudes whose z reading is high
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_3d(upper)
    assert err.value.code == "coverage" and "-z" in str(err.value)


def test_too_few_readings_are_refused() -> None:
    m, _ = one_turn((1.0, 1.0, 0.0), IDENTITY3, 7)
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_planar(m[:10])
    assert err.value.code == "too_few_samples" and "10 of the 20" in str(err.value)


def test_less_than_a_full_turn_is_refused() -> None:
    m, _ = one_turn((5.0, -3.0, 0.0), planted(1.05, 0.0, 0.95), 8, turns=0.8)
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_planar(m)
    assert err.value.code == "coverage" and "360° needed" in str(err.value)


def test_a_still_sensor_is_refused() -> None:
    rng = np.random.default_rng(9)
    still = np.array([20.0, -3.0, 1.0]) + 0.5 * rng.standard_normal((500, 3))
    with pytest.raises(MagFitRefused) as err:
        fit_magnetometer(still)
    assert err.value.code in ("weak_field", "not_ellipse", "axis_ratio")


def test_a_hyperbola_is_not_an_ellipse() -> None:
    t = np.linspace(-2.0, 2.0, 200)
    xy = np.column_stack([np.cosh(t), np.sinh(t)]) * 20.0
    xy = np.vstack([xy, -xy])
    m = np.column_stack([xy, np.zeros(len(xy))])
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_planar(m)
    assert err.value.code == "not_ellipse" and "hyperbola" in str(err.value)


def test_implausible_soft_iron_is_refused() -> None:
    m, _ = one_turn((0.0, 0.0, 0.0), planted(1.5, 0.0, 0.7), 10)
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_planar(m)
    assert err.value.code == "axis_ratio" and "steel" in str(err.value)
    # The limit is a parameter: a looser one takes the same readings.
    assert fit_soft_iron_planar(m, MagFitParams(min_axis_ratio=0.4)).axis_ratio < 0.6


def test_a_disturbed_turn_is_refused_for_its_residual() -> None:
    m, _ = one_turn((3.0, 3.0, 0.0), IDENTITY3, 11)
    rng = np.random.default_rng(11)
    m = m + 4.0 * rng.standard_normal(m.shape)  # a disturbance far above the sensor's noise
    with pytest.raises(MagFitRefused) as err:
        fit_soft_iron_planar(m)
    assert err.value.code == "residual" and "away from metal" in str(err.value)


def test_malformed_readings_are_refused_with_the_shape() -> None:
    with pytest.raises(Exception, match=r"\(n, 3\)"):
        fit_soft_iron_planar(np.zeros((30, 2)))
    bad = np.ones((30, 3))
    bad[3, 1] = np.nan
    with pytest.raises(Exception, match="NaN"):
        fit_soft_iron_planar(bad)


def test_parse_soft_iron_and_the_flags_round_trip() -> None:
    assert parse_soft_iron(None) == IDENTITY3
    w = parse_soft_iron("0.9,0.05,0.05,1.1")
    assert w == ((0.9, 0.05, 0.0), (0.05, 1.1, 0.0), (0.0, 0.0, 1.0))
    assert parse_soft_iron(soft_iron_flag(w)) == w
    nine = parse_soft_iron("1,0,0.1,0,1,0,0.1,0,1")
    assert nine[0][2] == 0.1 and len(soft_iron_flag(nine).split(",")) == 9
    for bad, words in (("1,2,3", "3 numbers"), ("a,b,c,d", "4 numbers"), ("1,1,1,1", "singular")):
        with pytest.raises(ValueError, match=words):
            parse_soft_iron(bad, "--soft-iron")
    c = MagCorrection((1.0, 2.0, 3.0), w)
    assert (
        c.flags() == "--hard-iron 1.0000,2.0000,3.0000 --soft-iron 0.90000,0.05000,0.05000,1.10000"
    )


def test_the_identity_correction_only_subtracts_the_hard_iron() -> None:
    c = MagCorrection((0.1, -0.2, 0.3))
    assert c.apply((1.0, 2.0, 3.0)) == (1.0 - 0.1, 2.0 + 0.2, 3.0 - 0.3)
    s = planted(1.1, 0.05, 0.9)
    assert np.allclose(np.array(inverse_soft_iron(s)) @ np.array(s), np.eye(3))


def test_the_simulator_default_is_unchanged_and_soft_iron_is_data() -> None:
    assert ImuParams().soft_iron == IDENTITY3
    params = sensor_params_from_dict({"imu": {"soft_iron": [[1.1, 0, 0], [0, 0.9, 0], [0, 0, 1]]}})
    assert params.imu.soft_iron == ((1.1, 0, 0), (0, 0.9, 0), (0, 0, 1))
    with pytest.raises(ValueError, match="3x3"):
        ImuParams(soft_iron=((1.0, 0.0), (0.0, 1.0)))  # type: ignore[arg-type]
    # The same seed with the identity planted explicitly gives the same readings.
    a, _ = one_turn((0.0981, -1.5143, 1.1018), IDENTITY3, 12, turns=0.1)
    imu = ImuParams()
    suite = SensorSuite(load_robot("p3at"), SensorParams(imu=imu), np.random.default_rng(12))
    frame = suite.poll(TrueMotion(0.0, Pose2D(0.0, 0.0, 0.3), 0.0, 0.0, 0.0, 0.0))
    assert frame.imu is not None and tuple(a[0]) == frame.imu.mag_ut


def test_the_benchmark_meets_the_targets(capsys: pytest.CaptureFixture[str]) -> None:
    results = run_cases(2, 1.1, math.radians(15.0))
    assert {r.case for r in results} == {name for name, _, _ in CASES} | {"sphere"}
    assert all(r.hard_iron_ut < 0.5 and r.axes_pct < 2.0 and r.soft_iron < 0.02 for r in results)
    assert calibration_bench_main(["--seeds", "1"]) == 0
    out = capsys.readouterr().out
    assert "hard iron µT" in out and "sphere" in out
    assert calibration_bench_main(["--turns", "0.5"]) == 2
