"""Fuzzy adaptive R: it moves R toward the noise the measurements really have."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.loc.adaptive_r import (
    FuzzyAdaptiveR,
    FuzzyAdaptiveRParams,
    fuzzy_correction,
    mismatch_memberships,
)
from core.loc.orientation import AngleKalman, AngleKalmanParams

TRUE_VAR = 0.01  # rad² (σ = 0.1 rad)


def _static_run(
    r0: float, adaptive: FuzzyAdaptiveRParams, n: int = 3000, seed: int = 0
) -> np.ndarray:
    rng = np.random.default_rng(seed)
    kf = AngleKalman(
        AngleKalmanParams(q_angle=1e-6, q_bias=1e-8, r_rad2=r0, adaptive=adaptive), angle_rad=0.5
    )
    history = []
    for _ in range(n):
        kf.step(0.02, 0.0, 0.5 + rng.normal(0.0, np.sqrt(TRUE_VAR)))
        history.append(kf.r_rad2)
    return np.array(history)


def test_r_increases_when_measurements_are_noisier_than_r_says() -> None:
    r = _static_run(r0=1e-4, adaptive=FuzzyAdaptiveRParams())
    assert r[-1] > 20 * 1e-4
    assert TRUE_VAR / 3 < np.median(r[-1000:]) < 3 * TRUE_VAR


def test_r_decreases_when_measurements_are_less_noisy_than_r_says() -> None:
    r = _static_run(r0=1.0, adaptive=FuzzyAdaptiveRParams())
    assert r[-1] < 0.1
    assert TRUE_VAR / 3 < np.median(r[-1000:]) < 3 * TRUE_VAR


def test_nothing_changes_before_the_window_is_full() -> None:
    tuner = FuzzyAdaptiveR(FuzzyAdaptiveRParams(window=10), r0=1e-3)
    for _ in range(9):
        assert tuner.update(innovation=1.0, s_theoretical=1e-3) == 1e-3
    assert tuner.update(innovation=1.0, s_theoretical=1e-3) > 1e-3


def test_r_stays_at_or_above_its_floor() -> None:
    params = FuzzyAdaptiveRParams(window=5, r_min=1e-3)
    tuner = FuzzyAdaptiveR(params, r0=1e-2)
    for _ in range(500):
        tuner.update(innovation=0.0, s_theoretical=1e-2)  # innovations far smaller than S
    assert tuner.r == pytest.approx(1e-3)


def test_the_thesis_literal_rule_signs_push_r_the_wrong_way() -> None:
    # NE → decrease with D = S - Ĉ: noisier measurements lower R further (see module doc).
    r = _static_run(r0=1e-4, adaptive=FuzzyAdaptiveRParams.thesis_literal(), n=1500)
    assert r[-1] < 1e-4


@given(st.floats(-50.0, 1.0))
def test_memberships_are_degrees_and_the_output_is_bounded(d: float) -> None:
    params = FuzzyAdaptiveRParams()
    mus = mismatch_memberships(d, params)
    assert all(0.0 <= mu <= 1.0 for mu in mus)
    u = fuzzy_correction(d, params)
    assert -1.0 <= u <= 1.0
    # Monotone: a larger mismatch (innovations smaller than expected) never raises R more.
    assert fuzzy_correction(min(d + 0.05, 1.0), params) <= u + 1e-12


def test_rule_centres_give_the_named_actions() -> None:
    params = FuzzyAdaptiveRParams()
    assert fuzzy_correction(0.0, params) == pytest.approx(0.0, abs=1e-9)
    assert fuzzy_correction(-2.0, params) > 0.95  # NE: increase
    assert fuzzy_correction(0.9, params) < -0.95  # PO: decrease


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="window"):
        FuzzyAdaptiveRParams(window=1)
    with pytest.raises(ValueError, match="gain"):
        FuzzyAdaptiveRParams(gain=1.5)
