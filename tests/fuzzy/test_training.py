"""Training: analytic gradients against finite differences, steepest descent, least squares."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from core.fuzzy import (
    InputVariable,
    Rule,
    TrainingDivergedError,
    TSNetwork,
    fit_consequents_least_squares,
    mean_squared_error,
    output_gradients,
    train_gradient_descent,
)
from core.fuzzy import MembershipFunction as MF
from tests.fuzzy.strategies import grid_net, one_input_net


def _mixed_net(linear: bool) -> TSNetwork:
    """Two inputs using every membership kind, a rule ignoring an input, two outputs."""
    a = InputVariable(
        "a",
        (
            ("LO", MF.sigmoid(-0.5, -0.4)),
            ("MID", MF.gaussian(0.1, 0.6)),
            ("HI", MF.triangular(0.2, 1.0, 1.9)),
        ),
    )
    b = InputVariable(
        "b", (("NEG", MF.triangular(-2.0, -2.0, 0.5)), ("POS", MF.gaussian(1.0, 0.8)))
    )
    rng = np.random.default_rng(11)
    rules = []
    antecedents = [(i, j) for i in range(3) for j in range(2)] + [(None, 1)]
    for ante in antecedents:
        if linear:
            rows = tuple(tuple(rng.normal(size=3).tolist()) for _ in range(2))
            rules.append(Rule(ante, (), rows))
        else:
            rules.append(Rule(ante, tuple(rng.normal(size=2).tolist())))
    return TSNetwork("mixed", [a, b], ["u", "v"], rules)


def _numeric_gradients(
    net: TSNetwork, x: np.ndarray, h: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    premise, consequent = net.premise_vector(), net.consequent_vector()
    shoulders = _shoulder_ties(net)

    def column(vector_premise: bool, p: int) -> np.ndarray:
        ups, downs = premise.copy(), premise.copy()
        upc, downc = consequent.copy(), consequent.copy()
        if vector_premise:
            for q in shoulders.get(p, [p]):
                ups[q] += h
                downs[q] -= h
        else:
            upc[p] += h
            downc[p] -= h
        plus = net.with_parameters(ups, upc).evaluate(x)
        minus = net.with_parameters(downs, downc).evaluate(x)
        return (plus - minus) / (2 * h)

    d_prem = np.stack([column(True, p) for p in range(premise.size)], axis=-1)
    d_cons = np.stack([column(False, p) for p in range(consequent.size)], axis=-1)
    return d_prem, d_cons


def _shoulder_ties(net: TSNetwork) -> dict[int, list[int]]:
    """A shoulder's tied corners must move together (else it stops being a shoulder)."""
    ties: dict[int, list[int]] = {}
    pos = 0
    for var in net.inputs:
        for _, mf in var.terms:
            if mf.kind == "triangular":
                for p in range(3):
                    tied = [pos + q for q in range(3) if mf.params[q] == mf.params[p]]
                    ties[pos + p] = tied
            pos += mf.n_params
    return ties


@pytest.mark.parametrize("linear", [False, True])
def test_output_gradients_match_finite_differences(linear: bool) -> None:
    net = _mixed_net(linear)
    # Samples away from the triangles' corners, where the derivative is defined.
    x = np.array([[-0.7, -0.3], [0.05, 0.9], [0.6, 1.4], [1.2, -1.0], [1.5, 0.2]])
    d_prem, d_cons = output_gradients(net, x)
    assert d_prem.shape == (5, 2, net.premise_vector().size)
    assert d_cons.shape == (5, 2, net.consequent_vector().size)
    num_prem, num_cons = _numeric_gradients(net, x)
    ties = _shoulder_ties(net)
    # For tied shoulder corners the finite difference moves them together: sum analytic ones.
    summed = d_prem.copy()
    for p, tied in ties.items():
        summed[..., p] = d_prem[..., tied].sum(axis=-1)
    np.testing.assert_allclose(summed, num_prem, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(d_cons, num_cons, rtol=1e-6, atol=1e-8)
    assert np.abs(d_prem).max() > 0.1  # the check is not vacuous


def test_output_gradients_of_one_sample_drop_the_batch_axis() -> None:
    net = _mixed_net(False)
    d_prem, d_cons = output_gradients(net, [0.1, 0.2])
    batch_prem, batch_cons = output_gradients(net, [[0.1, 0.2]])
    np.testing.assert_array_equal(d_prem, batch_prem[0])
    np.testing.assert_array_equal(d_cons, batch_cons[0])


def _teacher_and_data(rng: np.random.Generator) -> tuple[TSNetwork, np.ndarray, np.ndarray]:
    teacher = grid_net(2, 3, 1, rng)
    x = rng.uniform(-1.5, 1.5, size=(200, 2))
    return teacher, x, teacher.evaluate(x)


def test_gradient_descent_reduces_the_loss() -> None:
    rng = np.random.default_rng(21)
    teacher, x, y = _teacher_and_data(rng)
    # Student: same structure, centres shifted and consequents zeroed.
    student = teacher.with_parameters(
        teacher.premise_vector() + rng.normal(0.0, 0.1, teacher.premise_vector().size),
        np.zeros(teacher.consequent_vector().size),
    )
    trained, history = train_gradient_descent(student, x, y, learning_rate=0.1, epochs=300)
    assert len(history) == 301
    assert history[0] == pytest.approx(mean_squared_error(student, x, y))
    assert history[-1] == pytest.approx(mean_squared_error(trained, x, y))
    assert history[-1] < 0.01 * history[0]
    # A small enough step never increases the loss (steepest descent on a smooth cost).
    assert all(b <= a * (1 + 1e-9) for a, b in itertools.pairwise(history))


def test_training_only_one_part_leaves_the_other_untouched() -> None:
    rng = np.random.default_rng(22)
    teacher, x, y = _teacher_and_data(rng)
    start = teacher.with_parameters(teacher.premise_vector(), np.zeros(9))
    only_cons, h1 = train_gradient_descent(start, x, y, 0.5, 10, train_premise=False)
    assert only_cons.premise_vector().tolist() == start.premise_vector().tolist()
    assert h1[-1] < h1[0]
    only_prem, h2 = train_gradient_descent(teacher, x, y + 0.3, 0.5, 10, train_consequent=False)
    assert only_prem.consequent_vector().tolist() == teacher.consequent_vector().tolist()
    assert only_prem.premise_vector().tolist() != teacher.premise_vector().tolist()
    assert h2[-1] < h2[0]


def test_large_steps_keep_membership_functions_valid() -> None:
    net = _mixed_net(False)
    rng = np.random.default_rng(23)
    x = rng.uniform(-2.0, 2.0, size=(100, 2))
    y = rng.normal(size=(100, 2)) * 5.0
    trained, _ = train_gradient_descent(net, x, y, learning_rate=0.9, epochs=20)
    for var, old_var in zip(trained.inputs, net.inputs, strict=True):
        for (_, mf), (_, old) in zip(var.terms, old_var.terms, strict=True):
            assert mf.kind == old.kind
            if mf.kind == "gaussian":
                assert mf.params[1] > 0.0
            if mf.kind == "sigmoid":
                assert math.copysign(1.0, mf.params[1]) == math.copysign(1.0, old.params[1])
            if mf.kind == "triangular":
                left, mid, right = mf.params
                assert left <= mid <= right and left < right
                assert (left == mid) == (old.params[0] == old.params[1])  # shoulders stay


def test_divergence_is_reported() -> None:
    net = one_input_net([MF.gaussian(0.0, 1.0)], [], linear=[(0.0, 1.0)])
    x = np.linspace(-3.0, 3.0, 20)[:, None]
    with pytest.raises(TrainingDivergedError, match="lower the learning rate"):
        train_gradient_descent(net, x, 1e3 * x[:, 0], learning_rate=1e300, epochs=5)


def _one_input_gaussians(n_terms: int, half_range: float, linear: bool) -> TSNetwork:
    centres = np.linspace(-half_range, half_range, n_terms)
    width = 2 * half_range / (n_terms - 1)
    mfs = [MF.gaussian(float(c), width) for c in centres]
    if linear:
        return one_input_net(mfs, [], linear=[(0.0, 0.0)] * n_terms)
    return one_input_net(mfs, [0.0] * n_terms)


def test_least_squares_reproduces_a_line_exactly() -> None:
    net = _one_input_gaussians(3, 2.0, linear=True)
    x = np.linspace(-3.0, 3.0, 41)[:, None]
    fitted = fit_consequents_least_squares(net, x, 2.0 * x[:, 0] + 1.0)
    probe = np.linspace(-5.0, 5.0, 101)[:, None]  # also outside the training range
    np.testing.assert_allclose(fitted.evaluate(probe)[:, 0], 2.0 * probe[:, 0] + 1.0, atol=1e-9)
    assert fitted.premise_vector().tolist() == net.premise_vector().tolist()


def test_least_squares_fits_sine_over_a_period() -> None:
    net = _one_input_gaussians(7, math.pi, linear=True)
    x = np.linspace(-math.pi, math.pi, 400)[:, None]
    fitted = fit_consequents_least_squares(net, x, np.sin(x[:, 0]))
    error = np.abs(fitted.evaluate(x)[:, 0] - np.sin(x[:, 0])).max()
    assert error < 0.01
    constant = fit_consequents_least_squares(_one_input_gaussians(7, math.pi, False), x, np.sin(x))
    const_error = np.abs(constant.evaluate(x)[:, 0] - np.sin(x[:, 0])).max()
    assert error < const_error < 0.1  # linear consequents fit better than constants


def test_least_squares_recovers_a_teacher_with_several_outputs() -> None:
    rng = np.random.default_rng(24)
    teacher = grid_net(2, 3, 2, rng)
    x = rng.uniform(-1.5, 1.5, size=(300, 2))
    start = teacher.with_parameters(teacher.premise_vector(), np.zeros(18))
    fitted = fit_consequents_least_squares(start, x, teacher.evaluate(x))
    np.testing.assert_allclose(fitted.consequent_vector(), teacher.consequent_vector(), atol=1e-8)


def test_ridge_shrinks_the_consequents() -> None:
    net = _one_input_gaussians(5, 2.0, linear=True)
    x = np.linspace(-2.0, 2.0, 30)[:, None]
    y = np.sin(3.0 * x[:, 0])
    plain = fit_consequents_least_squares(net, x, y)
    ridged = fit_consequents_least_squares(net, x, y, ridge=1.0)
    assert np.linalg.norm(ridged.consequent_vector()) < np.linalg.norm(plain.consequent_vector())
    assert mean_squared_error(ridged, x, y) > mean_squared_error(plain, x, y)


def test_training_inputs_are_checked() -> None:
    net = _one_input_gaussians(3, 1.0, linear=False)
    with pytest.raises(ValueError, match=r"expected targets of shape \(4, 1\)"):
        fit_consequents_least_squares(net, np.zeros((4, 1)), np.zeros(5))
    with pytest.raises(ValueError, match="inputs must be finite"):
        train_gradient_descent(net, [[math.nan]], [0.0])
    with pytest.raises(ValueError, match="learning_rate must be > 0"):
        train_gradient_descent(net, [[0.0]], [0.0], learning_rate=0.0)
    with pytest.raises(ValueError, match="ridge must be >= 0"):
        fit_consequents_least_squares(net, [[0.0]], [0.0], ridge=-1.0)
