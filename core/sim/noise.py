"""Sonar noise models and the text form used on command lines and in settings.

A reading is first the true range of the nearest echo in the beam (metres, from the sonar
mount), or "no echo". The model then, in this order:

1. specular miss: when the angle between the beam axis and the normal of the surface that
   gave the echo exceeds ``specular_max_incidence_rad``, the sound glances off and the
   reading becomes "no echo";
2. dropout: with probability ``dropout_prob`` an echo is lost ("no echo");
3. range noise on the echoes left: ``additive`` adds N(0, sigma^2) metres, ``multiplicative``
   scales by a factor N(1, sigma^2) (the thesis's noise test, "mean 1, standard deviation
   0.5", read as an unbiased factor).

"No echo" reads as the sonar's maximum range. Range noise is applied to echoes only: a
missing echo has no time of flight to perturb, and noising it would invent obstacles out
of empty space. Every result is clipped to ``[min_range_m, max_range_m]``.

Random draws do not depend on the outcome (one normal and one uniform per reading whenever
the model uses them), so a seeded run is reproducible however the geometry changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from core.types import BoolArray, FloatArray

NoiseKind = Literal["none", "additive", "multiplicative"]

__all__ = ["NoiseKind", "SonarNoise", "apply_noise", "parse_noise"]

_FORMS = (
    "accepted forms: 'none'; 'thesis' (= mult:0.5); or comma-separated terms "
    "'add:SIGMA_M' | 'mult:SIGMA', 'dropout:PROB', 'specular:MAX_INCIDENCE_DEG', "
    "e.g. 'mult:0.1,dropout:0.02,specular:70' (at most one of add/mult)"
)


@dataclass(frozen=True, slots=True)
class SonarNoise:
    """How sonar readings depart from the true range (see the module docstring).

    ``sigma`` is in metres for ``additive`` and dimensionless for ``multiplicative``.
    ``specular_max_incidence_rad`` is the largest incidence angle (between the beam axis and
    the surface normal) that still returns an echo; ``None`` disables specular misses.
    """

    kind: NoiseKind = "none"
    sigma: float = 0.0
    dropout_prob: float = 0.0
    specular_max_incidence_rad: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("none", "additive", "multiplicative"):
            raise ValueError(f"unknown noise kind {self.kind!r}; {_FORMS}")
        if not (self.sigma >= 0.0 and math.isfinite(self.sigma)):
            raise ValueError(f"noise sigma must be finite and >= 0, got {self.sigma}")
        if not 0.0 <= self.dropout_prob <= 1.0:
            raise ValueError(f"dropout probability must be in [0, 1], got {self.dropout_prob}")
        limit = self.specular_max_incidence_rad
        if limit is not None and not 0.0 <= limit <= 0.5 * math.pi:
            raise ValueError(
                f"specular incidence limit must be in [0, 90] deg, got {math.degrees(limit):g} deg"
            )


def _number(term: str, value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"noise term {term!r} needs a number; {_FORMS}") from None
    if not math.isfinite(number):
        raise ValueError(f"noise term {term!r} needs a finite number; {_FORMS}")
    return number


def parse_noise(spec: str) -> SonarNoise:
    """Parse ``"none"``, ``"thesis"`` or a term list like ``"mult:0.1,dropout:0.02"``.

    Raises ``ValueError`` naming the accepted forms when the text does not fit them.
    """
    text = spec.strip().lower()
    if text in ("", "none"):
        return SonarNoise()
    if text == "thesis":
        return SonarNoise(kind="multiplicative", sigma=0.5)
    kind: NoiseKind = "none"
    sigma = 0.0
    dropout = 0.0
    specular: float | None = None
    seen: set[str] = set()
    for raw in text.split(","):
        term = raw.strip()
        name, sep, value = term.partition(":")
        name = name.strip()
        if not sep or name not in ("add", "mult", "dropout", "specular"):
            raise ValueError(f"bad noise term {term!r} in {spec!r}; {_FORMS}")
        family = "range" if name in ("add", "mult") else name
        if family in seen:
            raise ValueError(f"noise term {name!r} given twice in {spec!r}; {_FORMS}")
        seen.add(family)
        number = _number(term, value.strip())
        if name in ("add", "mult"):
            kind = "additive" if name == "add" else "multiplicative"
            sigma = number
        elif name == "dropout":
            dropout = number
        else:
            specular = math.radians(number)
    try:
        return SonarNoise(kind, sigma, dropout, specular)
    except ValueError as err:
        raise ValueError(f"bad noise spec {spec!r}: {err}; {_FORMS}") from None


def apply_noise(
    true_range_m: FloatArray,
    echo: BoolArray,
    incidence_rad: FloatArray | None,
    noise: SonarNoise,
    rng: np.random.Generator,
    min_range_m: float,
    max_range_m: float,
) -> FloatArray:
    """Turn true ranges into readings (new array), following the module docstring.

    ``true_range_m[i]`` is the nearest echo's range where ``echo[i]``; elsewhere it is
    ignored. ``incidence_rad`` is needed only when specular misses are enabled.
    """
    count = true_range_m.shape[0]
    heard = echo.copy()
    limit = noise.specular_max_incidence_rad
    if limit is not None:
        if incidence_rad is None:
            raise ValueError("specular misses need the incidence angle of each echo")
        heard &= incidence_rad <= limit
    if noise.dropout_prob > 0.0:
        heard &= rng.random(count) >= noise.dropout_prob
    ranges = true_range_m.copy()
    if noise.kind == "additive":
        ranges += noise.sigma * rng.standard_normal(count)
    elif noise.kind == "multiplicative":
        ranges *= 1.0 + noise.sigma * rng.standard_normal(count)
    ranges[~heard] = max_range_m
    np.clip(ranges, min_range_m, max_range_m, out=ranges)
    return ranges
