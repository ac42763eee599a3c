"""Membership functions: layer 1 of a Takagi-Sugeno network.

Three shapes, each a frozen value with its parameters in a fixed order:

``gaussian`` ``(c, a)``
    ``mu(x) = exp(-((x - c) / a)**2)``, the thesis form (eq. 3.2); ``a > 0`` is the width at
    which ``mu`` has fallen to ``1/e``.
``sigmoid`` ``(c, a)``
    ``mu(x) = 1 / (1 + exp(-(x - c) / a))`` (eq. 3.3); ``a < 0`` gives a decreasing curve, so a
    left shoulder is a sigmoid with negative ``a``. ``a`` must not be zero.
``triangular`` ``(l, c, r)``
    0 at ``l`` and ``r``, 1 at ``c``, linear in between. ``l == c`` makes a left shoulder (1 for
    every ``x <= c``), ``c == r`` a right shoulder (1 for every ``x >= c``). Requires
    ``l <= c <= r`` and ``l < r``.

Units are whatever the input variable uses (the network's input name says which, e.g.
``heading_error_deg``); ``c``, ``a``, ``l``, ``r`` share that unit.

Every function is vectorised: a scalar in gives a ``float`` out, an array in gives an array of
the same shape. Values lie in ``[0, 1]`` for every non-NaN input (infinities included); NaN in
gives NaN out. :meth:`MembershipFunction.gradient` returns ``d mu / d params`` and
:meth:`MembershipFunction.log_gradient` ``d log(mu) / d params``, both with a trailing axis of
length ``len(params)``; the triangle's kinks get the subgradient 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from core.fuzzy.errors import FuzzyConfigError

__all__ = ["PARAMETER_NAMES", "MembershipFunction", "MembershipKind"]

MembershipKind = Literal["gaussian", "sigmoid", "triangular"]
FloatArray = npt.NDArray[np.float64]

#: Parameter names per kind, in the order they appear in ``params`` (and in JSON files).
PARAMETER_NAMES: dict[str, tuple[str, ...]] = {
    "gaussian": ("c", "a"),
    "sigmoid": ("c", "a"),
    "triangular": ("l", "c", "r"),
}


@dataclass(frozen=True, slots=True)
class MembershipFunction:
    """One fuzzy set over one input: ``kind`` and its ``params`` (see the module docstring).

    Construction validates the parameters and raises :class:`FuzzyConfigError` (a
    ``ValueError``) naming the bad value; ``params`` is stored as a tuple of floats.
    """

    kind: MembershipKind
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        names = PARAMETER_NAMES.get(self.kind)
        if names is None:
            raise FuzzyConfigError(
                f"kind: unknown membership kind {self.kind!r} "
                f"(expected one of {', '.join(PARAMETER_NAMES)})"
            )
        try:
            params = tuple(float(p) for p in self.params)
        except (TypeError, ValueError) as exc:
            raise FuzzyConfigError(
                f"params: {self.kind} parameters must be numbers {names}, got {self.params!r}"
            ) from exc
        if len(params) != len(names):
            raise FuzzyConfigError(
                f"params: {self.kind} takes {len(names)} parameters {names}, "
                f"got {len(params)}: {list(params)}"
            )
        for name, value in zip(names, params, strict=True):
            if not math.isfinite(value):
                raise FuzzyConfigError(f"params: {self.kind} {name} must be finite, got {value}")
        _check_shape(self.kind, params)
        object.__setattr__(self, "params", params)

    # Convenience constructors read better in code than a kind string and a tuple.
    @classmethod
    def gaussian(cls, c: float, a: float) -> MembershipFunction:
        return cls("gaussian", (c, a))

    @classmethod
    def sigmoid(cls, c: float, a: float) -> MembershipFunction:
        return cls("sigmoid", (c, a))

    @classmethod
    def triangular(cls, left: float, centre: float, right: float) -> MembershipFunction:
        return cls("triangular", (left, centre, right))

    @property
    def n_params(self) -> int:
        return len(self.params)

    @overload
    def __call__(self, x: float) -> float: ...
    @overload
    def __call__(self, x: npt.ArrayLike) -> float | FloatArray: ...
    def __call__(self, x: npt.ArrayLike) -> float | FloatArray:
        xa = np.asarray(x, dtype=np.float64)
        # Far-out inputs overflow intermediate terms to inf on purpose; the final value is
        # still exact (0 or 1), so the floating-point warnings carry no information.
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            mu = _value(self.kind, self.params, xa)
        return float(mu) if mu.ndim == 0 else mu

    def gradient(self, x: npt.ArrayLike) -> FloatArray:
        """``d mu / d params`` at ``x``, shape ``x.shape + (n_params,)``."""
        xa = np.asarray(x, dtype=np.float64)
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            return _gradient(self.kind, self.params, xa, log=False)

    def log_gradient(self, x: npt.ArrayLike) -> FloatArray:
        """``d log(mu) / d params`` at ``x``, shape ``x.shape + (n_params,)``.

        This is what the product T-norm needs (the log of a product is a sum). It is 0 where
        ``mu`` is exactly 0 (a triangle outside its support), where no small change of the
        parameters can raise the firing above zero.
        """
        xa = np.asarray(x, dtype=np.float64)
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            return _gradient(self.kind, self.params, xa, log=True)


def _check_shape(kind: str, params: tuple[float, ...]) -> None:
    if kind == "gaussian" and params[1] <= 0.0:
        raise FuzzyConfigError(f"params: gaussian width a must be > 0, got a={params[1]}")
    if kind == "sigmoid" and params[1] == 0.0:
        raise FuzzyConfigError(
            "params: sigmoid slope a must be non-zero (negative for a decreasing curve), got a=0"
        )
    if kind == "triangular":
        left, centre, right = params
        if left > centre:
            raise FuzzyConfigError(f"params: triangular l must be <= c, got l={left} > c={centre}")
        if centre > right:
            raise FuzzyConfigError(f"params: triangular c must be <= r, got c={centre} > r={right}")
        if left == right:
            raise FuzzyConfigError(
                f"params: triangular l < r required (zero width), got l = c = r = {left}"
            )


def _sigmoid(z: FloatArray) -> FloatArray:
    # One exp of a non-positive number: never overflows, exact in both tails.
    e = np.exp(-np.abs(z))
    return np.where(z >= 0.0, 1.0 / (1.0 + e), e / (1.0 + e))


def _triangle_edges(params: tuple[float, ...], x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rising and falling edge values; a shoulder's edge is the constant 1."""
    left, centre, right = params
    rise = np.ones_like(x) if left == centre else (x - left) / (centre - left)
    fall = np.ones_like(x) if centre == right else (right - x) / (right - centre)
    return rise, fall


def _value(kind: str, params: tuple[float, ...], x: FloatArray) -> FloatArray:
    if kind == "gaussian":
        z = (x - params[0]) / params[1]
        return np.asarray(np.exp(-(z * z)), dtype=np.float64)
    if kind == "sigmoid":
        return _sigmoid((x - params[0]) / params[1])
    rise, fall = _triangle_edges(params, x)
    return np.asarray(np.clip(np.minimum(rise, fall), 0.0, 1.0), dtype=np.float64)


def _gradient(kind: str, params: tuple[float, ...], x: FloatArray, *, log: bool) -> FloatArray:
    if kind == "gaussian":
        c, a = params
        z = (x - c) / a
        # log mu = -z^2: d/dc = 2 z / a, d/da = 2 z^2 / a.
        grad = np.stack([2.0 * z / a, 2.0 * z * z / a], axis=-1)
        if log:
            return grad
        mu = np.exp(-(z * z))
        # mu = 0 far out while z is huge: the product is 0, not inf * 0.
        return np.where(mu[..., None] > 0.0, grad * mu[..., None], 0.0)
    if kind == "sigmoid":
        c, a = params
        z = (x - c) / a
        s = _sigmoid(z)
        # d mu / dz = s (1 - s), d log mu / dz = 1 - s; dz/dc = -1/a, dz/da = -z/a.
        dz = (1.0 - s) if log else s * (1.0 - s)
        grad = np.stack([-dz / a, -dz * z / a], axis=-1)
        return np.where(dz[..., None] > 0.0, grad, 0.0)
    left, centre, right = params
    rising = (x > left) & (x < centre)
    falling = (x > centre) & (x < right)
    width_l = centre - left if centre > left else 1.0
    width_r = right - centre if right > centre else 1.0
    d_left = np.where(rising, (x - centre) / width_l**2, 0.0)
    d_centre = np.where(rising, -(x - left) / width_l**2, 0.0) + np.where(
        falling, (right - x) / width_r**2, 0.0
    )
    d_right = np.where(falling, (x - centre) / width_r**2, 0.0)
    grad = np.stack([d_left, d_centre, d_right], axis=-1)
    if not log:
        return grad
    mu = _value(kind, params, x)[..., None]
    return np.where(mu > 0.0, grad / np.where(mu > 0.0, mu, 1.0), 0.0)
