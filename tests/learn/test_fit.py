"""Training recovers known networks and improves perturbed ones (core.fuzzy.training,
core.learn.fit): the hybrid rule, the adaptive steepest descent, least squares with a prior."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.fuzzy import InputVariable, Rule, TSNetwork, load_network, train_gradient_descent
from core.fuzzy import MembershipFunction as MF
from core.fuzzy.training import fit_consequents_least_squares, train_hybrid
from core.learn import FitParams, fit_network, output_rmse
from core.nav.params import PARAMS_DIR

WALL = PARAMS_DIR / "wall_following_left.json"
AVOID = PARAMS_DIR / "obstacle_avoidance.json"


def _inputs(rng: np.random.Generator, n: int) -> np.ndarray:
    """Side and front forces over the ranges wall following meets."""
    return np.column_stack([rng.uniform(0.0, 22.0, n), rng.uniform(0.0, 9.0, n)])


def _perturbed(net: TSNetwork, rng: np.random.Generator, premise: float, consequent: float):
    p, c = net.premise_vector(), net.consequent_vector()
    return net.with_parameters(
        p * rng.uniform(1.0 - premise, 1.0 + premise, p.size) + premise * 0.1,
        c + rng.normal(0.0, consequent, c.size),
    )


def test_least_squares_recovers_the_consequents_exactly() -> None:
    true = load_network(WALL)
    rng = np.random.default_rng(1)
    x = _inputs(rng, 1500)
    y = true.evaluate(x)
    wrong = _perturbed(true, rng, 0.0, 10.0)
    fitted = fit_consequents_least_squares(wrong, x, y)
    assert output_rmse(fitted, x, y)[0] < 1e-8
    assert np.allclose(fitted.consequent_vector(), true.consequent_vector(), atol=1e-6)


def test_hybrid_recovers_a_known_network_from_its_own_outputs() -> None:
    true = load_network(WALL)
    rng = np.random.default_rng(2)
    x = _inputs(rng, 1500)
    y = true.evaluate(x)
    start = _perturbed(true, rng, 0.1, 5.0)
    before = output_rmse(start, x, y)[0]
    fitted, history = train_hybrid(start, x, y, epochs=150)
    after = output_rmse(fitted, x, y)[0]
    assert before > 3.0
    assert after < 0.05 * before and after < 0.1  # degrees: near 0
    assert all(b <= a for a, b in itertools.pairwise(history))  # never rises
    fresh = _inputs(rng, 500)  # and it is the network, not just the samples
    assert output_rmse(fitted, fresh, true.evaluate(fresh))[0] < 0.2


def test_adaptive_gradient_never_rises_and_improves() -> None:
    true = load_network(AVOID)
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 12.0, (800, 1))
    y = true.evaluate(x)
    start = _perturbed(true, rng, 0.15, 4.0)
    _fitted, history = train_gradient_descent(
        start, x, y, learning_rate=1.0, epochs=120, adaptive=True
    )
    assert len(history) == 121
    assert all(b <= a for a, b in itertools.pairwise(history))
    assert history[-1] < 0.2 * history[0]
    # A huge first step is undone, not fatal.
    _, wild = train_gradient_descent(start, x, y, learning_rate=1e9, epochs=10, adaptive=True)
    assert wild[-1] <= wild[0]


@pytest.mark.parametrize("method", ["lse", "gradient", "hybrid"])
def test_every_method_improves_a_perturbed_network_on_held_out_data(method: str) -> None:
    true = load_network(WALL)
    rng = np.random.default_rng(4)
    x = _inputs(rng, 1200)
    y = true.evaluate(x) + rng.normal(0.0, 1.0, (1200, 1))  # noisy demonstrations
    held = _inputs(rng, 400)
    start = _perturbed(true, rng, 0.05, 6.0)
    result = fit_network(start, x, y, FitParams(method=method, epochs=60))
    before = output_rmse(start, held, true.evaluate(held))[0]
    after = output_rmse(result.network, held, true.evaluate(held))[0]
    assert after < 0.5 * before, (method, before, after)
    assert [v.name for v in result.network.inputs] == ["side_force", "front_force"]


def test_the_prior_keeps_rules_the_data_never_fire() -> None:
    hand = load_network(WALL)
    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(0.0, 3.0, 400), rng.uniform(0.0, 0.5, 400)])
    y = np.full((400, 1), 5.0)  # only the low-force corner is demonstrated
    fitted = fit_consequents_least_squares(hand, x, y, ridge=1.0, prior=hand.consequent_vector())
    zeroed = fit_consequents_least_squares(hand, x, y, ridge=1.0)
    far = np.array([[20.0, 8.0]])  # both inputs very large: never seen
    assert fitted.evaluate(far)[0, 0] == pytest.approx(hand.evaluate(far)[0, 0], abs=0.5)
    assert abs(zeroed.evaluate(far)[0, 0]) < 1.0  # without the prior it collapses to 0
    assert output_rmse(fitted, x, y)[0] < 1.0


def test_keep_order_keeps_terms_in_order() -> None:
    """Premises only (so relabelling terms is no way out): the data pull term B past C."""

    def net(b_centre: float) -> TSNetwork:
        v = InputVariable(
            "x",
            (
                ("A", MF.gaussian(0.0, 3.0)),
                ("B", MF.gaussian(b_centre, 2.5)),
                ("C", MF.gaussian(10.0, 3.0)),
            ),
        )
        rules = [Rule((0,), (0.0,)), Rule((1,), (10.0,)), Rule((2,), (0.0,))]
        return TSNetwork("n", [v], ["y"], rules)

    x = np.linspace(-2.0, 16.0, 400)[:, None]
    y = net(13.0).evaluate(x)

    def centres(keep_order: bool) -> list[float]:
        fitted, _ = train_gradient_descent(
            net(5.0), x, y, learning_rate=0.5, epochs=300, train_consequent=False,
            adaptive=True, keep_order=keep_order,
        )  # fmt: skip
        return [mf.params[0] for _, mf in fitted.inputs[0].terms]

    free = centres(False)
    assert free != sorted(free)  # unconstrained, B ends beyond C
    kept = centres(True)
    assert kept == sorted(kept)
