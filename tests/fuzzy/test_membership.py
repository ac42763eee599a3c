"""Membership functions: shapes, range, validation and derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.fuzzy import FuzzyConfigError, MembershipFunction
from tests.fuzzy.strategies import memberships

MF = MembershipFunction
any_float = st.floats(allow_nan=False)  # includes +-inf and +-1.8e308


@given(mf=memberships(), x=any_float)
def test_values_lie_in_unit_interval_for_any_input(mf: MembershipFunction, x: float) -> None:
    mu = mf(x)
    assert isinstance(mu, float)
    assert 0.0 <= mu <= 1.0


@given(mf=memberships(), xs=st.lists(any_float, min_size=1, max_size=20))
def test_vectorised_call_matches_scalar_calls(mf: MembershipFunction, xs: list[float]) -> None:
    arr = np.array(xs).reshape(-1, 1)
    mu = mf(arr)
    assert isinstance(mu, np.ndarray) and mu.shape == arr.shape
    assert mu.ravel().tolist() == [mf(x) for x in xs]


def test_gaussian_thesis_form() -> None:
    mf = MF.gaussian(2.0, 0.5)
    assert mf(2.0) == 1.0
    assert mf(2.5) == pytest.approx(math.exp(-1.0))
    assert mf(1.5) == pytest.approx(math.exp(-1.0))
    assert mf(3.0) == pytest.approx(math.exp(-4.0))


def test_sigmoid_direction_follows_sign_of_slope() -> None:
    rising, falling = MF.sigmoid(10.0, 5.0), MF.sigmoid(10.0, -5.0)
    assert rising(10.0) == falling(10.0) == 0.5
    assert rising(15.0) == pytest.approx(1.0 / (1.0 + math.exp(-1.0)))
    assert falling(15.0) == pytest.approx(1.0 / (1.0 + math.exp(1.0)))
    assert rising(1e6) == 1.0 and falling(1e6) == 0.0
    # The lower tail keeps relative precision instead of collapsing to 0 early.
    assert rising(10.0 - 5.0 * 50.0) == pytest.approx(math.exp(-50.0), rel=1e-12)


def test_triangle_and_shoulders() -> None:
    tri = MF.triangular(-1.0, 0.0, 2.0)
    assert [tri(x) for x in (-2.0, -1.0, -0.5, 0.0, 1.0, 2.0, 3.0)] == [
        0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0
    ]  # fmt: skip
    left = MF.triangular(0.0, 0.0, 4.0)
    assert left(-1e9) == 1.0 and left(0.0) == 1.0 and left(1.0) == 0.75 and left(4.0) == 0.0
    right = MF.triangular(-4.0, 0.0, 0.0)
    assert right(1e9) == 1.0 and right(-1.0) == 0.75 and right(-4.0) == 0.0


def test_nan_in_gives_nan_out() -> None:
    for mf in (MF.gaussian(0, 1), MF.sigmoid(0, 1), MF.triangular(-1, 0, 1)):
        assert math.isnan(mf(float("nan")))


@pytest.mark.parametrize(
    ("kind", "params", "message"),
    [
        ("gaussian", (0.0, -1.5), "gaussian width a must be > 0, got a=-1.5"),
        ("gaussian", (0.0, 0.0), "gaussian width a must be > 0, got a=0.0"),
        ("sigmoid", (0.0, 0.0), "sigmoid slope a must be non-zero"),
        ("triangular", (2.0, 1.0, 3.0), "l must be <= c, got l=2.0 > c=1.0"),
        ("triangular", (0.0, 3.0, 2.0), "c must be <= r, got c=3.0 > r=2.0"),
        ("triangular", (1.0, 1.0, 1.0), "zero width"),
        ("gaussian", (0.0,), "gaussian takes 2 parameters ('c', 'a'), got 1"),
        ("triangular", (0.0, 1.0), "triangular takes 3 parameters"),
        ("gaussian", (float("inf"), 1.0), "c must be finite, got inf"),
        ("trapezoid", (0.0, 1.0), "unknown membership kind 'trapezoid'"),
        ("gaussian", ("x", 1.0), "must be numbers"),
    ],
)
def test_invalid_parameters_name_the_bad_value(
    kind: str, params: tuple[object, ...], message: str
) -> None:
    with pytest.raises(ValueError, match=r"^(params|kind): ") as info:
        MF(kind, params)  # type: ignore[arg-type]
    assert isinstance(info.value, FuzzyConfigError)
    assert message in str(info.value)


def test_params_are_normalised_to_float_tuple() -> None:
    mf = MF("gaussian", [1, 2])  # type: ignore[arg-type]
    assert mf.params == (1.0, 2.0) and all(type(p) is float for p in mf.params)
    assert mf == MF.gaussian(1.0, 2.0) and hash(mf) == hash(MF.gaussian(1.0, 2.0))


def _away_from_kinks(mf: MembershipFunction, x: float, margin: float) -> bool:
    if mf.kind != "triangular":
        return True
    return all(abs(x - p) > margin for p in mf.params)


@settings(max_examples=200)
@given(mf=memberships(), x=st.floats(-20.0, 20.0))
def test_gradient_matches_central_differences(mf: MembershipFunction, x: float) -> None:
    h = 1e-6
    if not _away_from_kinks(mf, x, 1e-3):
        return
    grad = mf.gradient(x)
    assert grad.shape == (mf.n_params,)
    for p in range(mf.n_params):
        plus, minus = list(mf.params), list(mf.params)
        plus[p] += h
        minus[p] -= h
        if mf.kind == "triangular" and (
            mf.params[0] == mf.params[1] or mf.params[1] == mf.params[2]
        ):
            # Moving one corner of a shoulder alone turns it into a triangle; keep them tied.
            for q in range(3):
                if q != p and mf.params[q] == mf.params[p]:
                    plus[q], minus[q] = plus[p], minus[p]
        numeric = (MF(mf.kind, tuple(plus))(x) - MF(mf.kind, tuple(minus))(x)) / (2 * h)
        tied = [q for q in range(mf.n_params) if mf.params[q] == mf.params[p]]
        analytic = sum(grad[q] for q in tied) if mf.kind == "triangular" else grad[p]
        assert analytic == pytest.approx(numeric, rel=1e-4, abs=1e-6)


@given(mf=memberships(), x=st.floats(-20.0, 20.0))
def test_log_gradient_is_gradient_over_value(mf: MembershipFunction, x: float) -> None:
    mu = mf(x)
    log_grad, grad = mf.log_gradient(x), mf.gradient(x)
    if mu > 1e-12:
        np.testing.assert_allclose(log_grad * mu, grad, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(log_grad))
    if mf.kind == "triangular" and mu == 0.0:
        # Outside its support no small parameter change lifts the firing above zero.
        assert np.all(log_grad == 0.0)


def test_gradient_is_finite_and_zero_far_out() -> None:
    xs = np.array([-np.inf, -1e300, 1e300, np.inf])
    for mf in (MF.gaussian(0.0, 1.0), MF.sigmoid(0.0, 1.0), MF.triangular(-1.0, 0.0, 1.0)):
        grad = mf.gradient(xs)
        assert grad.shape == (4, mf.n_params)
        assert np.all(grad == 0.0)
