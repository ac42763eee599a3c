"""The structure of a Takagi-Sugeno network: input variables with their terms, and rules.

Both are frozen values. :func:`validate_structure` checks that a set of rules fits its inputs
and outputs (term indices in range, one consequent per output) and names the offending field
when it does not; :class:`core.fuzzy.TSNetwork` calls it on construction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.fuzzy.errors import FuzzyConfigError
from core.fuzzy.membership import MembershipFunction

__all__ = ["InputVariable", "Rule", "validate_structure"]


@dataclass(frozen=True, slots=True)
class InputVariable:
    """A named input and its ordered fuzzy terms ``((label, mf), ...)``."""

    name: str
    terms: tuple[tuple[str, MembershipFunction], ...]

    def __post_init__(self) -> None:
        terms = tuple((str(label), mf) for label, mf in self.terms)
        if not terms:
            raise FuzzyConfigError(f"input {self.name!r}: needs at least one term")
        labels = [label for label, _ in terms]
        for label, mf in terms:
            if not isinstance(mf, MembershipFunction):
                raise FuzzyConfigError(
                    f"input {self.name!r}: term {label!r} must be a MembershipFunction, "
                    f"got {type(mf).__name__}"
                )
            if labels.count(label) > 1:
                raise FuzzyConfigError(f"input {self.name!r}: duplicate term label {label!r}")
        object.__setattr__(self, "terms", terms)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(label for label, _ in self.terms)

    def index(self, label: str) -> int:
        """Position of the term called ``label``; FuzzyConfigError listing the labels if none."""
        for j, (name, _) in enumerate(self.terms):
            if name == label:
                return j
        raise FuzzyConfigError(
            f"unknown term {label!r} for input {self.name!r} (terms: {', '.join(self.labels)})"
        )


@dataclass(frozen=True, slots=True)
class Rule:
    """One IF-THEN rule.

    ``antecedent[k]`` is the term index used for input ``k`` (``None``: the rule ignores that
    input). Give either ``consequent`` (one constant per output) or ``linear`` (per output
    ``(bias, c_1, .., c_n)``, linear in the inputs) and leave the other empty.
    """

    antecedent: tuple[int | None, ...]
    consequent: tuple[float, ...]
    linear: tuple[tuple[float, ...], ...] | None = None
    label: str = ""

    def __post_init__(self) -> None:
        ante = tuple(None if a is None else _as_index(a, self.label) for a in self.antecedent)
        object.__setattr__(self, "antecedent", ante)
        object.__setattr__(self, "consequent", tuple(float(v) for v in self.consequent))
        if self.linear is not None:
            if self.consequent:
                raise FuzzyConfigError(
                    f"rule {self.label!r}: give either constant consequent or linear "
                    f"coefficients, not both (consequent={list(self.consequent)})"
                )
            lin = tuple(tuple(float(v) for v in row) for row in self.linear)
            object.__setattr__(self, "linear", lin)

    @property
    def is_linear(self) -> bool:
        return self.linear is not None


def _as_index(value: object, label: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise FuzzyConfigError(
            f"rule {label!r}: antecedent entries must be term indices or None, got {value!r}"
        )
    return int(value)


def validate_structure(
    inputs: tuple[InputVariable, ...], outputs: tuple[str, ...], rules: tuple[Rule, ...]
) -> None:
    """Check that rules fit the inputs and outputs; FuzzyConfigError naming the field if not."""

    def dup(names: Sequence[str]) -> str | None:
        return next((n for n in names if list(names).count(n) > 1), None)

    if not inputs or not all(isinstance(v, InputVariable) for v in inputs):
        raise FuzzyConfigError(f"inputs: need at least one InputVariable, got {inputs!r}")
    if (name := dup([v.name for v in inputs])) is not None:
        raise FuzzyConfigError(f"inputs: duplicate input name {name!r}")
    if not outputs:
        raise FuzzyConfigError("outputs: need at least one output name")
    if (name := dup(list(outputs))) is not None:
        raise FuzzyConfigError(f"outputs: duplicate output name {name!r}")
    if not rules:
        raise FuzzyConfigError("rules: need at least one rule")
    n_in, n_out = len(inputs), len(outputs)
    for i, rule in enumerate(rules):
        where = f"rules[{i}]" + (f" ({rule.label})" if rule.label else "")
        if not isinstance(rule, Rule):
            raise FuzzyConfigError(f"{where}: expected a Rule, got {type(rule).__name__}")
        if len(rule.antecedent) != n_in:
            raise FuzzyConfigError(
                f"{where}.antecedent: expected {n_in} entries (one per input), "
                f"got {len(rule.antecedent)}: {list(rule.antecedent)}"
            )
        for k, (var, term) in enumerate(zip(inputs, rule.antecedent, strict=True)):
            if term is not None and not 0 <= term < len(var.terms):
                raise FuzzyConfigError(
                    f"{where}.antecedent[{k}]: term index {term} out of range for input "
                    f"{var.name!r} ({len(var.terms)} terms: {', '.join(var.labels)})"
                )
        if rule.linear is None:
            if len(rule.consequent) != n_out:
                raise FuzzyConfigError(
                    f"{where}.consequent: expected {n_out} values (one per output "
                    f"{list(outputs)}), got {list(rule.consequent)}"
                )
            values: list[float] = list(rule.consequent)
        else:
            if len(rule.linear) != n_out or any(len(row) != n_in + 1 for row in rule.linear):
                raise FuzzyConfigError(
                    f"{where}.linear: expected {n_out} rows of (bias + {n_in} coefficients), "
                    f"got {[list(row) for row in rule.linear]}"
                )
            values = [v for row in rule.linear for v in row]
        if not all(np.isfinite(values)):
            raise FuzzyConfigError(f"{where}: consequent values must be finite, got {values}")
