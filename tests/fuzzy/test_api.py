"""The public surface of core.fuzzy is pinned: other packages code against these names."""

from __future__ import annotations

import core.fuzzy

EXPECTED = {
    "PARAMETER_NAMES",
    "FuzzyConfigError",
    "FuzzyError",
    "InputVariable",
    "MembershipFunction",
    "MembershipKind",
    "Rule",
    "TSNetwork",
    "TrainingDivergedError",
    "fit_consequents_least_squares",
    "load_network",
    "mean_squared_error",
    "network_from_dict",
    "network_to_dict",
    "output_gradients",
    "save_network",
    "train_gradient_descent",
}


def test_public_names_are_pinned() -> None:
    assert set(core.fuzzy.__all__) == EXPECTED
    for name in EXPECTED:
        assert getattr(core.fuzzy, name) is not None


def test_error_tree() -> None:
    assert issubclass(core.fuzzy.FuzzyConfigError, ValueError)
    assert issubclass(core.fuzzy.FuzzyConfigError, core.fuzzy.FuzzyError)
    assert issubclass(core.fuzzy.TrainingDivergedError, core.fuzzy.FuzzyError)
