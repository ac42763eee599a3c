"""Position EKF/UKF adapters: equal to the hand-written equations, SPD, gating, static init."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import pytest

from core.loc.errors import ConfigurationError
from core.loc.position import (
    FilterKind,
    PositionEKF,
    PositionFilter,
    PositionUKF,
    StaticInitialisation,
    StaticInitParams,
    make_position_filter,
)
from core.loc.position_model import (
    PositionFilterParams,
    control_matrix,
    ekf_predict,
    ekf_update,
    encoder_jacobian,
    encoder_measurement,
    rssi_jacobian,
    rssi_measurement,
    transition_matrix,
)
from core.loc.rssi import crlb_static_position, rssi_expected_dbm
from core.loc.synthetic import SyntheticConfig, generate, thesis_access_points

APS = thesis_access_points()
X0 = np.array([4.8593, 7.0954, 0.0, 0.0, 0.0, 0.0])


def _random_inputs(
    rng: np.random.Generator, n: int
) -> list[tuple[float, np.ndarray, float, np.ndarray, np.ndarray]]:
    return [
        (
            float(rng.uniform(0.01, 0.1)),  # dt
            rng.normal(0.0, 0.5, size=2),  # accel
            float(rng.uniform(-math.pi, math.pi)),  # yaw
            rng.normal(0.0, 1.0, size=2),  # encoder z
            rng.normal(-45.0, 5.0, size=len(APS)),  # RSSI per AP
        )
        for _ in range(n)
    ]


def test_ekf_adapter_equals_the_numpy_equations() -> None:
    params = PositionFilterParams(rssi_gate_chi2=None)
    ekf = PositionEKF(params, X0)
    x, P = X0.copy(), params.p0
    for dt, accel, yaw, z_enc, z_rssi in _random_inputs(np.random.default_rng(0), 300):
        ekf.predict(dt, accel)
        x, P = ekf_predict(
            x, P, transition_matrix(dt), params.process_noise(dt), control_matrix(dt), accel
        )
        np.testing.assert_allclose(ekf.x, x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ekf.P, P, rtol=0, atol=1e-9)
        ekf.update_encoders(z_enc, yaw)
        x, P = ekf_update(
            x, P, z_enc, encoder_measurement(x, yaw), encoder_jacobian(yaw), params.r_encoder
        )
        for ap, z in zip(APS, z_rssi, strict=True):
            ekf.update_rssi(ap, float(z))
            R = np.array([[params.r_rssi_db2]])
            x, P = ekf_update(x, P, np.array([z]), rssi_measurement(x, ap), rssi_jacobian(x, ap), R)
        np.testing.assert_allclose(ekf.x, x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ekf.P, P, rtol=0, atol=1e-9)


def test_ukf_equals_a_linear_kalman_filter_on_the_linear_sub_problem() -> None:
    # Predict + encoder updates are linear: the unscented transform is then exact.
    params = PositionFilterParams()
    ukf = PositionUKF(params, X0)
    x, P = X0.copy(), params.p0
    for dt, accel, yaw, z_enc, _ in _random_inputs(np.random.default_rng(1), 300):
        ukf.predict(dt, accel)
        x, P = ekf_predict(
            x, P, transition_matrix(dt), params.process_noise(dt), control_matrix(dt), accel
        )
        ukf.update_encoders(z_enc, yaw)
        x, P = ekf_update(
            x, P, z_enc, encoder_measurement(x, yaw), encoder_jacobian(yaw), params.r_encoder
        )
        np.testing.assert_allclose(ukf.x, x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ukf.P, P, rtol=0, atol=1e-9)


def test_ukf_and_ekf_agree_closely_on_a_weakly_nonlinear_rssi_update() -> None:
    # Far from the APs with a small P, the RSSI model is nearly linear over the sigma spread.
    params = PositionFilterParams(p0_diag=(0.01,) * 6, rssi_gate_chi2=None)
    ekf, ukf = PositionEKF(params, X0), PositionUKF(params, X0)
    for f in (ekf, ukf):
        f.predict(0.05, (0.0, 0.0))
        f.update_rssi(APS[0], -52.0)
    np.testing.assert_allclose(ukf.x, ekf.x, atol=1e-4)
    np.testing.assert_allclose(ukf.P, ekf.P, atol=1e-5)


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_covariance_stays_symmetric_positive_definite_over_a_long_run(kind: FilterKind) -> None:
    run = generate(SyntheticConfig(duration_s=100.0), np.random.default_rng(5))
    filt = make_position_filter(kind, PositionFilterParams(), np.zeros(6))  # far start
    smallest = math.inf
    for k in range(run.n):
        filt.predict(0.05, run.accel_xy_mps2[k])
        filt.update_encoders(run.encoder_z_mps[k], float(run.heading_rad[k]))
        for i, ap in enumerate(APS):
            filt.update_rssi(ap, float(run.rssi_dbm[k, i]))
        P = filt.P
        assert np.max(np.abs(P - P.T)) <= 1e-12 * np.max(np.abs(P))
        smallest = min(smallest, float(np.linalg.eigvalsh(P).min()))
    assert smallest > 0.0


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_rssi_outliers_are_gated_and_counted(kind: FilterKind) -> None:
    params = PositionFilterParams(p0_diag=(0.25, 0.25, 0.1, 0.1, 0.01, 0.01))
    truth = (5.0, 5.0)
    x0 = np.array([*truth, 0.0, 0.0, 0.0, 0.0])
    filt = make_position_filter(kind, params, x0)
    expected = rssi_expected_dbm(APS[3], *truth)
    before = filt.x
    rejected = filt.update_rssi(APS[3], expected + 60.0)  # a reflection or a wrong AP
    assert params.rssi_gate_chi2 is not None
    assert not rejected.accepted and rejected.mahalanobis_sq > params.rssi_gate_chi2
    assert filt.gated_count == 1
    np.testing.assert_array_equal(filt.x, before)
    accepted = filt.update_rssi(APS[3], expected + 2.0)
    assert accepted.accepted and filt.gated_count == 1
    # Without a gate the same outlier drags the estimate.
    open_gate = make_position_filter(kind, PositionFilterParams(rssi_gate_chi2=None), x0)
    assert open_gate.update_rssi(APS[3], expected + 60.0).accepted
    assert math.dist(open_gate.x[:2], truth) > 0.5


@pytest.mark.parametrize("method", ["filter", "least_squares"])
def test_static_initialisation_restarts_the_filter_near_the_truth(
    method: Literal["filter", "least_squares"],
) -> None:
    truth = (5.0, 10.0)
    cfg = SyntheticConfig(duration_s=10.0, static_xy_m=truth)
    run = generate(cfg, np.random.default_rng(21))
    params = PositionFilterParams()
    filt: PositionFilter = make_position_filter("ekf", params, np.zeros(6))  # far start
    init = StaticInitialisation(StaticInitParams(duration_s=10.0, method=method), APS)
    done_at = None
    for k in range(run.n):
        rssi = [(ap.name, float(run.rssi_dbm[k, i])) for i, ap in enumerate(APS)]
        if init.feed(
            filt, 0.05, rssi, float(run.heading_rad[k]), run.accel_xy_mps2[k], run.encoder_z_mps[k]
        ):
            done_at = k
            break
    assert done_at == 199 and init.done and init.elapsed_s == pytest.approx(10.0)
    assert init.result_xy is not None
    # Restarted as the thesis's moving phase: found position, zero velocity and biases.
    np.testing.assert_array_equal(filt.x[2:], np.zeros(4))
    np.testing.assert_allclose(filt.x[:2], init.result_xy)
    error = math.dist(init.result_xy, truth)
    if method == "least_squares":
        bound = crlb_static_position(APS, 3.0, truth, n_samples=200)
        assert error < 4 * bound
        # The position block is the inverse Fisher information of the averaged readings.
        fix_bound = crlb_static_position(APS, 3.0, init.result_xy, n_samples=200)
        assert math.sqrt(np.trace(filt.P[:2, :2])) == pytest.approx(fix_bound, rel=1e-3)
    else:
        assert error < 4.0  # the thesis got (4.86, 7.10) for (5, 10): 2.9 m
        np.testing.assert_array_equal(filt.P, params.p0)


def test_bad_inputs_are_refused_with_a_message() -> None:
    params = PositionFilterParams()
    with pytest.raises(ConfigurationError, match="'ekf' or 'ukf'"):
        make_position_filter("kalman", params, X0)  # type: ignore[arg-type]
    ekf = PositionEKF(params, X0)
    with pytest.raises(ConfigurationError, match="accel_xy must have 2 elements"):
        ekf.predict(0.05, (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="one entry per state"):
        PositionFilterParams(q_diag=(1.0, 1.0))


def test_q_per_second_equals_the_thesis_per_step_q_at_its_sample_time() -> None:
    thesis = PositionFilterParams()
    per_s = thesis.per_second()
    np.testing.assert_allclose(per_s.process_noise(0.05), thesis.process_noise(0.05))
    np.testing.assert_allclose(per_s.process_noise(0.1), 2 * thesis.process_noise(0.05))
