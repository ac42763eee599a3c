"""TSNetwork inference: the five layers, the fast paths, underflow, NaN and construction."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.fuzzy import FuzzyConfigError, InputVariable, Rule, TSNetwork, _compiled, _small
from core.fuzzy import MembershipFunction as MF
from tests.fuzzy.strategies import grid_net, networks, one_input_net

moderate = st.floats(-30.0, 30.0)
anything = st.floats(allow_nan=False)


def _inputs(data: st.DataObject, net: TSNetwork, elements: st.SearchStrategy[float]) -> np.ndarray:
    return np.array([data.draw(elements) for _ in range(net.n_inputs)])


@settings(max_examples=150)
@given(data=st.data(), net=networks())
def test_normalised_firing_sums_to_one_for_any_input(data: st.DataObject, net: TSNetwork) -> None:
    x = _inputs(data, net, anything)
    raw, w_bar = net.firing(x)
    assert raw.shape == w_bar.shape == (net.n_rules,)
    assert np.all(raw >= 0.0) and np.all(raw <= 1.0)
    assert np.all(w_bar >= 0.0)
    assert math.isclose(w_bar.sum(), 1.0, rel_tol=1e-12)


@settings(max_examples=150)
@given(data=st.data(), net=networks())
def test_evaluate_one_equals_evaluate_equals_batch_rows(
    data: st.DataObject, net: TSNetwork
) -> None:
    # Linear consequents are linear in x, so astronomically large inputs only give inf there.
    wide = st.floats(-1e6, 1e6) if any(r.is_linear for r in net.rules) else anything
    elements = data.draw(st.sampled_from([moderate, wide]))
    rows = np.array([_inputs(data, net, elements) for _ in range(4)])
    batch = net.evaluate(rows)
    assert batch.shape == (4, net.n_outputs)
    for row, expected in zip(rows, batch, strict=True):
        single = net.evaluate(row)
        fast = net.evaluate_one(row.tolist())
        assert single.shape == (net.n_outputs,)
        assert isinstance(fast, tuple) and all(type(v) is float for v in fast)
        # Sums of rule outputs may cancel: compare on the scale of the largest rule output.
        scale = 1.0 + np.abs(net.rule_outputs(row)).max()
        np.testing.assert_allclose(single, expected, rtol=1e-9, atol=1e-11 * scale)
        np.testing.assert_allclose(fast, expected, rtol=1e-9, atol=1e-9 * scale)


@settings(max_examples=100)
@given(data=st.data(), net=networks(max_inputs=2))
def test_python_loop_and_array_kernel_agree(data: st.DataObject, net: TSNetwork) -> None:
    compiled = net.compiled
    x = _inputs(data, net, moderate)
    rule_terms = [np.flatnonzero(r).tolist() for r in compiled.incidence]
    small = _small.build(
        compiled.terms.mfs,
        compiled.terms.input_of_term.tolist(),
        rule_terms,
        compiled.coef.tolist(),
        compiled.is_linear,
        1e-300,
    )
    via_loop = _compiled.evaluate_one(dataclasses.replace(compiled, small=small), x)
    via_arrays = _compiled.evaluate_one(dataclasses.replace(compiled, small=None), x)
    np.testing.assert_allclose(via_loop, via_arrays, rtol=1e-9, atol=1e-9)


@given(data=st.data(), net=networks())
def test_raw_firing_is_product_of_memberships(data: st.DataObject, net: TSNetwork) -> None:
    x = _inputs(data, net, moderate)
    mus = net.memberships(x)
    assert [m.shape for m in mus] == [(len(v.terms),) for v in net.inputs]
    raw, _ = net.firing(x)
    for rule, w in zip(net.rules, raw, strict=True):
        expected = math.prod(mus[k][t] for k, t in enumerate(rule.antecedent) if t is not None)
        assert w == pytest.approx(expected, rel=1e-9, abs=1e-300)


def test_layers_by_hand_for_a_two_input_network() -> None:
    a = InputVariable("a", (("LO", MF.gaussian(0.0, 1.0)), ("HI", MF.gaussian(2.0, 1.0))))
    b = InputVariable("b", (("NEG", MF.sigmoid(0.0, -1.0)), ("POS", MF.sigmoid(0.0, 1.0))))
    rules = [
        Rule((0, 1), (10.0,), label="lo-pos"),
        Rule((1, None), (), ((1.0, 2.0, -3.0),), label="hi"),
    ]
    net = TSNetwork("hand", [a, b], ["u"], rules)
    x = (0.5, 1.0)
    w1 = math.exp(-0.25) * (1.0 / (1.0 + math.exp(-1.0)))
    w2 = math.exp(-(1.5**2))
    f2 = 1.0 + 2.0 * 0.5 - 3.0 * 1.0
    expected = (w1 * 10.0 + w2 * f2) / (w1 + w2)
    assert net.evaluate_one(x)[0] == pytest.approx(expected, rel=1e-12)
    assert net.evaluate(x)[0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(net.rule_outputs(x), [[10.0], [f2]])


def test_all_firings_underflow_falls_back_to_strongest_rule() -> None:
    # Two narrow gaussians 1 apart: at x = 40 both memberships underflow to exactly 0.
    net = one_input_net([MF.gaussian(0.0, 0.1), MF.gaussian(1.0, 0.1)], [-5.0, 7.0])
    raw, w_bar = net.firing([40.0])
    assert np.all(raw == 0.0)
    np.testing.assert_allclose(w_bar, [0.0, 1.0])  # the nearer rule takes over
    assert net.evaluate_one([40.0]) == (7.0,)
    assert net.evaluate_one([-40.0]) == (-5.0,)


def test_underflow_fallback_is_the_exact_softmax_of_log_firings() -> None:
    # Centres 0.01 apart, width 1: at x = 50.005 both firings underflow, yet their ratio is e.
    net = one_input_net([MF.gaussian(0.0, 1.0), MF.gaussian(0.01, 1.0)], [0.0, 1.0])
    x = 50.005
    log_w = np.array([-(x**2), -((x - 0.01) ** 2)])
    expected = 1.0 / (1.0 + math.exp(log_w[0] - log_w[1]))
    assert net.firing([x])[0].sum() == 0.0
    assert net.evaluate_one([x])[0] == pytest.approx(expected, rel=1e-9)
    # Continuous across the switch: just inside the normal path the same formula holds.
    x_in = 20.005
    inside = 1.0 / (1.0 + math.exp(-(x_in**2) + (x_in - 0.01) ** 2))
    assert net.firing([x_in])[0].sum() > _compiled.TINY_TOTAL_FIRING
    assert net.evaluate_one([x_in])[0] == pytest.approx(inside, rel=1e-9)


@given(far=anything, near=moderate)
def test_an_input_all_rules_share_cannot_tip_the_balance(far: float, near: float) -> None:
    # Every rule tests x0 with the same single term, so x0 scales all firings alike and the
    # output depends on x1 alone, even when x0 is so far out that every firing underflows.
    x0 = InputVariable("x0", (("ONLY", MF.gaussian(1.0, 0.5)),))
    x1 = InputVariable("x1", (("A", MF.gaussian(0.0, 3.0)), ("B", MF.sigmoid(2.0, 1.5))))
    net = TSNetwork("shared", [x0, x1], ["y"], [Rule((0, 0), (-2.0,)), Rule((0, 1), (5.0,))])
    reference = net.evaluate_one([1.0, near])[0]
    assert net.evaluate_one([far, near])[0] == pytest.approx(reference, rel=1e-12, abs=1e-12)
    assert net.evaluate([[far, near]])[0, 0] == pytest.approx(reference, rel=1e-12, abs=1e-12)


def test_triangles_outside_every_support_use_rules_with_fewest_zeros() -> None:
    tri = MF.triangular
    a = InputVariable("a", (("L", tri(-1.0, 0.0, 1.0)), ("R", tri(1.0, 2.0, 3.0))))
    b = InputVariable("b", (("L", tri(-1.0, 0.0, 1.0)), ("R", tri(0.0, 1.0, 2.0))))
    rules = [Rule((i, j), (10.0 * i + j,)) for i in range(2) for j in range(2)]
    net = TSNetwork("tri", [a, b], ["y"], rules)
    x = [5.0, 0.75]  # a is outside both triangles, b inside both
    raw, w_bar = net.firing(x)
    assert np.all(raw == 0.0)
    # Every rule has one zero (from a); among them b's memberships 0.25 and 0.75 decide.
    np.testing.assert_allclose(w_bar, [0.125, 0.375, 0.125, 0.375])
    assert net.evaluate_one(x)[0] == pytest.approx(0.125 * 0 + 0.375 * 1 + 0.125 * 10 + 0.375 * 11)


def test_nan_input_gives_nan_output_without_warnings() -> None:
    for net in (
        grid_net(4, 3, 2, np.random.default_rng(1)),
        grid_net(1, 3, 1, np.random.default_rng(2)),
    ):
        x = [0.0] * net.n_inputs
        x[0] = float("nan")
        assert all(math.isnan(v) for v in net.evaluate_one(x))
        batch = net.evaluate([x, [0.0] * net.n_inputs])
        assert np.all(np.isnan(batch[0])) and np.all(np.isfinite(batch[1]))


def test_infinite_inputs_saturate() -> None:
    net = grid_net(2, 3, 1, np.random.default_rng(3))
    far = net.evaluate_one([1e9, -1e9])
    assert net.evaluate_one([math.inf, -math.inf]) == pytest.approx(far, rel=1e-12)
    assert all(math.isfinite(v) for v in far)


def test_explain_accounts_for_the_output() -> None:
    net = grid_net(2, 3, 2, np.random.default_rng(4))
    x = [0.3, -0.8]
    info = net.explain(x)
    assert info["inputs"] == {"x0": 0.3, "x1": -0.8}
    memberships = info["memberships"]
    assert isinstance(memberships, dict) and set(memberships["x0"]) == {"T0", "T1", "T2"}
    rules = info["rules"]
    assert isinstance(rules, list) and len(rules) == 9
    assert [r["label"] for r in rules][:2] == ["R1", "R2"]  # unlabelled rules get positions
    for o, name in enumerate(net.outputs):
        total = sum(r["weight"] * r["output"][name] for r in rules)
        assert total == pytest.approx(net.evaluate_one(x)[o], rel=1e-9)
        assert info["outputs"][name] == pytest.approx(total, rel=1e-12)  # type: ignore[index]
    assert sum(r["weight"] for r in rules) == pytest.approx(1.0)


def test_parameter_vectors_round_trip_and_are_validated() -> None:
    net = grid_net(2, 3, 2, np.random.default_rng(5), linear=True)
    premise, consequent = net.premise_vector(), net.consequent_vector()
    assert premise.size == 2 * 3 * 2
    assert consequent.size == 9 * 2 * 3
    assert net.with_parameters(premise, consequent) == net
    shifted = net.with_parameters(premise, consequent + 1.0)
    assert shifted != net and shifted.premise_vector().tolist() == premise.tolist()
    with pytest.raises(FuzzyConfigError, match="expected 12 premise and 54 consequent"):
        net.with_parameters(premise[:-1], consequent)
    bad = premise.copy()
    bad[3] = -0.4  # width of x0's gaussian term T1
    with pytest.raises(FuzzyConfigError, match=r"x0\.T1: params: gaussian width a must be > 0"):
        net.with_parameters(bad, consequent)


def test_grid_builds_labelled_rules_in_table_order() -> None:
    var = InputVariable(
        "e", (("N", MF.sigmoid(-1, -0.2)), ("Z", MF.gaussian(0, 0.5)), ("P", MF.sigmoid(1, 0.2)))
    )
    net = TSNetwork.grid("g", [var], ["u"], {("P",): [-1.0], ("Z",): [0.0], ("N",): [1.0]})
    assert [r.label for r in net.rules] == ["R1", "R2", "R3"]
    assert [r.antecedent for r in net.rules] == [(2,), (1,), (0,)]
    assert net.evaluate_one([5.0]) == pytest.approx((-1.0,), abs=1e-6)
    with pytest.raises(
        FuzzyConfigError, match="unknown term 'X' for input 'e' \\(terms: N, Z, P\\)"
    ):
        TSNetwork.grid("g", [var], ["u"], {("X",): [1.0]})
    with pytest.raises(FuzzyConfigError, match="expected one label per input"):
        TSNetwork.grid("g", [var], ["u"], {("N", "Z"): [1.0]})


@pytest.mark.parametrize(
    ("rules", "message"),
    [
        (
            [Rule((3,), (1.0,))],
            r"rules\[0\].antecedent\[0\]: term index 3 out of range for input 'x'",
        ),
        ([Rule((0, 1), (1.0,))], r"rules\[0\].antecedent: expected 1 entries"),
        ([Rule((0,), (1.0, 2.0))], r"rules\[0\].consequent: expected 1 values"),
        ([Rule((0,), (), ((1.0,),), label="L")], r"rules\[0\] \(L\).linear: expected 1 rows"),
        ([Rule((0,), (math.inf,))], r"consequent values must be finite"),
        ([], "rules: need at least one rule"),
    ],
)
def test_structure_errors_name_the_field(rules: list[Rule], message: str) -> None:
    var = InputVariable("x", (("A", MF.gaussian(0, 1)), ("B", MF.gaussian(1, 1))))
    with pytest.raises(FuzzyConfigError, match=message):
        TSNetwork("n", [var], ["y"], rules)


def test_rule_and_input_validation() -> None:
    with pytest.raises(FuzzyConfigError, match="either constant consequent or linear"):
        Rule((0,), (1.0,), ((1.0, 0.0),))
    with pytest.raises(FuzzyConfigError, match="term indices or None"):
        Rule((True,), (1.0,))
    with pytest.raises(FuzzyConfigError, match="duplicate term label 'A'"):
        InputVariable("x", (("A", MF.gaussian(0, 1)), ("A", MF.gaussian(1, 1))))
    var = InputVariable("x", (("A", MF.gaussian(0, 1)),))
    with pytest.raises(FuzzyConfigError, match="duplicate input name 'x'"):
        TSNetwork("n", [var, var], ["y"], [Rule((0, 0), (1.0,))])
    with pytest.raises(FuzzyConfigError, match="duplicate output name 'y'"):
        TSNetwork("n", [var], ["y", "y"], [Rule((0,), (1.0, 2.0))])


def test_input_shape_errors_say_what_is_expected() -> None:
    net = grid_net(2, 3, 1, np.random.default_rng(6))
    for bad in ([1.0], [1.0, 2.0, 3.0], [[[1.0, 2.0]]]):
        with pytest.raises(ValueError, match=r"expected input of shape \(2,\) or \(batch, 2\)"):
            net.evaluate(bad)
        with pytest.raises(ValueError, match="expected input of shape"):
            net.evaluate_one(bad)  # type: ignore[arg-type]


def test_networks_are_values() -> None:
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    a, b = grid_net(2, 2, 1, rng_a), grid_net(2, 2, 1, rng_b)
    assert a == b and hash(a) == hash(b) and a is not b
    assert "rules=4" in repr(a)
    with pytest.raises(AttributeError):
        a.name = "other"  # type: ignore[misc]
    assert not a.compiled.incidence.flags.writeable


def test_evaluate_one_agrees_with_evaluate_on_the_largest_navigator_network() -> None:
    # 4 inputs x 3 terms, 81 rules, 2 outputs: the arbiter's size. Its speed is a benchmark
    # (nfnav bench --profile: micro.fuzzy_evaluate_one_us), not a timed test.
    net = grid_net(4, 3, 2, np.random.default_rng(8))
    x = (0.1, -0.3, 0.7, 0.2)
    fast = net.evaluate_one(x)
    assert isinstance(fast, tuple) and len(fast) == 2
    np.testing.assert_allclose(fast, net.evaluate(np.array(x)), rtol=1e-12)
