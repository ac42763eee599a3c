"""Hypothesis strategies and small builders for fuzzy networks used across the tests."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import strategies as st

from core.fuzzy import InputVariable, MembershipFunction, Rule, TSNetwork

KINDS = ("gaussian", "sigmoid", "triangular")
centres = st.floats(-10.0, 10.0, allow_nan=False)
widths = st.floats(0.05, 5.0, allow_nan=False)
values = st.floats(-10.0, 10.0, allow_nan=False)


@st.composite
def memberships(draw: st.DrawFn, kinds: tuple[str, ...] = KINDS) -> MembershipFunction:
    kind = draw(st.sampled_from(kinds))
    c = draw(centres)
    if kind == "gaussian":
        return MembershipFunction.gaussian(c, draw(widths))
    if kind == "sigmoid":
        return MembershipFunction.sigmoid(c, draw(widths) * draw(st.sampled_from((-1.0, 1.0))))
    shape = draw(st.sampled_from(("triangle", "left", "right")))
    left = c if shape == "left" else c - draw(widths)
    right = c if shape == "right" else c + draw(widths)
    return MembershipFunction.triangular(left, c, right)


@st.composite
def networks(
    draw: st.DrawFn,
    max_inputs: int = 3,
    max_terms: int = 3,
    kinds: tuple[str, ...] = KINDS,
    linear: bool | None = None,
) -> TSNetwork:
    """Random valid networks: full grids or random rule subsets, constant or linear."""
    n_in = draw(st.integers(1, max_inputs))
    n_out = draw(st.integers(1, 2))
    inputs = []
    for k in range(n_in):
        n_terms = draw(st.integers(1, max_terms))
        terms = tuple((f"T{j}", draw(memberships(kinds))) for j in range(n_terms))
        inputs.append(InputVariable(f"x{k}", terms))
    sizes = [len(v.terms) for v in inputs]
    if draw(st.booleans()):
        antecedents: list[tuple[int | None, ...]] = list(
            itertools.product(*(range(s) for s in sizes))
        )
    else:
        entry = [st.one_of(st.none(), st.integers(0, s - 1)) for s in sizes]
        antecedents = draw(st.lists(st.tuples(*entry), min_size=1, max_size=12))
    is_linear = draw(st.booleans()) if linear is None else linear
    rules = []
    for i, ante in enumerate(antecedents):
        if is_linear:
            rows = tuple(tuple(draw(values) for _ in range(n_in + 1)) for _ in range(n_out))
            rules.append(Rule(ante, (), rows, f"R{i + 1}"))
        else:
            rules.append(Rule(ante, tuple(draw(values) for _ in range(n_out)), None, f"R{i + 1}"))
    return TSNetwork("random", inputs, [f"y{o}" for o in range(n_out)], rules, "test net", 3)


def grid_net(
    n_inputs: int, n_terms: int, n_outputs: int, rng: np.random.Generator, linear: bool = False
) -> TSNetwork:
    """A full-grid network over [-1, 1]: sigmoid shoulders and gaussians in between."""
    cs = np.linspace(-1.0, 1.0, n_terms)
    inputs = []
    for k in range(n_inputs):
        terms = [("T0", MembershipFunction.sigmoid(cs[0], -0.3))]
        terms += [(f"T{j}", MembershipFunction.gaussian(cs[j], 0.4)) for j in range(1, n_terms - 1)]
        terms += [(f"T{n_terms - 1}", MembershipFunction.sigmoid(cs[-1], 0.3))]
        inputs.append(InputVariable(f"x{k}", tuple(terms)))
    rules = []
    for combo in itertools.product(range(n_terms), repeat=n_inputs):
        if linear:
            rows = tuple(tuple(rng.normal(size=n_inputs + 1).tolist()) for _ in range(n_outputs))
            rules.append(Rule(combo, (), rows))
        else:
            rules.append(Rule(combo, tuple(rng.normal(size=n_outputs).tolist())))
    return TSNetwork("grid", inputs, [f"y{o}" for o in range(n_outputs)], rules)


def one_input_net(
    mfs: list[MembershipFunction],
    consequents: list[float],
    linear: list[tuple[float, float]] | None = None,
) -> TSNetwork:
    """One input ``x``, one output ``y``, rule i uses term i."""
    var = InputVariable("x", tuple((f"T{j}", mf) for j, mf in enumerate(mfs)))
    if linear is None:
        rules = [Rule((j,), (c,)) for j, c in enumerate(consequents)]
    else:
        rules = [Rule((j,), (), (row,)) for j, row in enumerate(linear)]
    return TSNetwork("one", [var], ["y"], rules)
