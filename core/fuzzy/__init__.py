"""Takagi-Sugeno neuro-fuzzy networks: memberships, rules, inference, training, JSON files.

The five layers (thesis section 3.2) are described in :mod:`core.fuzzy.network`; membership
shapes in :mod:`core.fuzzy.membership`; steepest descent and least squares in
:mod:`core.fuzzy.training`; the file format in :mod:`core.fuzzy.io`; the exception tree in
:mod:`core.fuzzy.errors`.

``TSNetwork.evaluate_one`` is the control-loop path. Networks of up to about 15 rules are
evaluated by a plain Python loop, larger ones by a numpy kernel that takes the product
T-norm as one matrix product in log space; which one is picked once, at construction.
"""

from core.fuzzy.errors import FuzzyConfigError, FuzzyError, TrainingDivergedError
from core.fuzzy.io import load_network, network_from_dict, network_to_dict, save_network
from core.fuzzy.membership import PARAMETER_NAMES, MembershipFunction, MembershipKind
from core.fuzzy.network import InputVariable, Rule, TSNetwork
from core.fuzzy.training import (
    fit_consequents_least_squares,
    mean_squared_error,
    output_gradients,
    train_gradient_descent,
)

__all__ = [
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
]
