"""Exceptions of the localiser.

Tree::

    LocError                 anything the localiser refuses
    ├── CalibrationError     a calibration or model fit whose data cannot be trusted
    └── ConfigurationError   parameters that make no sense (negative noise, unknown AP, ...)

Each message says what was wrong and how to fix it.
"""

from __future__ import annotations

__all__ = ["CalibrationError", "ConfigurationError", "LocError"]


class LocError(Exception):
    """Base of every error raised by :mod:`core.loc`."""


class CalibrationError(LocError):
    """A calibration or fit was refused (too few, degenerate or inconsistent samples)."""


class ConfigurationError(LocError, ValueError):
    """A parameter set or an input that cannot be used."""
