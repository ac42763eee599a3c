"""Exceptions of :mod:`core.fuzzy`.

::

    FuzzyError                      base of everything this package raises on purpose
    ├── FuzzyConfigError(ValueError)  a membership function, rule, network or JSON file is
    │                                 malformed; the message names the offending field (a JSON
    │                                 path when the problem came from a file), the bad value and
    │                                 what was expected
    └── TrainingDivergedError(ArithmeticError)
                                      gradient descent produced a non-finite loss or parameter

Both configuration errors derive from :class:`ValueError` so callers that only know the
standard library still catch them.
"""

from __future__ import annotations

__all__ = ["FuzzyConfigError", "FuzzyError", "TrainingDivergedError"]


class FuzzyError(Exception):
    """Base class of the errors raised by :mod:`core.fuzzy`."""


class FuzzyConfigError(FuzzyError, ValueError):
    """A fuzzy network description is invalid (see the message for where and why)."""


class TrainingDivergedError(FuzzyError, ArithmeticError):
    """Training left the finite numbers; lower the learning rate."""
