"""Fuzzy online tuning of a scalar measurement covariance R (thesis 4.4.2.3, ref. 129).

At every Kalman update i, with innovation r_i = z_i - H x_i⁻:

* sample covariance over the last N innovations:  Ĉ_i = (1/N) Σ_{j=i-N+1..i} r_j r_jᵀ  (4.57)
* theoretical innovation covariance:              S_i = H P_i⁻ Hᵀ + R_i               (4.58)
* mismatch:                                        D_i = S_i - Ĉ_i

D goes into a zero-order Takagi-Sugeno system with three terms on the normalised mismatch
d = D / S (dimensionless, d <= 1 because Ĉ >= 0; normalising makes one set of membership
ranges serve any sensor and unit):

* NE (negative: the innovations are larger than the filter expects), a falling sigmoid
  1 / (1 + exp((d - c_NE) / a)) with c_NE = -0.3, a = 0.08;
* CE (zero), a Gaussian exp(-(d / w)²) with w = 0.2;
* PO (positive: the innovations are smaller than expected), a rising sigmoid
  1 / (1 + exp(-(d - c_PO) / a)) with c_PO = +0.3.

The output u = Σ μ_k f_k / Σ μ_k lies in [-1, 1] and the correction is ΔR = g u R (a step of at
most g relative to the current R, so the same gain works for 1e-6 rad² and 40 dB²); then
R ← clip(R + ΔR, R_min, R_max).

Rule signs. The thesis lists "NE → decrease, CE → keep, PO → increase" for D = S - Ĉ. Read
literally that lowers R when the measurements are noisier than R says, which drives R the wrong
way (the gap grows and the rule pushes harder). The consequents here default to
NE → increase, CE → keep, PO → decrease, which is the thesis's table applied to Ĉ - S and what
ref. 129 does; ``FuzzyAdaptiveRParams.thesis_literal()`` keeps the literal signs for comparison.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = ["FuzzyAdaptiveR", "FuzzyAdaptiveRParams", "fuzzy_correction", "mismatch_memberships"]


@dataclass(frozen=True, slots=True)
class FuzzyAdaptiveRParams:
    """Window, membership ranges (on d = D / S), rule consequents and limits of the tuner.

    ``consequents`` are the outputs f of the rules for (NE, CE, PO); ``gain`` is the largest
    relative change of R per update; ``r_min``/``r_max`` bound R in the measurement's squared
    unit (the floor keeps the filter from trusting a sensor absolutely).
    """

    window: int = 30
    ne_centre: float = -0.3
    po_centre: float = 0.3
    sigmoid_slope: float = 0.08
    ce_width: float = 0.2
    consequents: tuple[float, float, float] = (1.0, 0.0, -1.0)
    gain: float = 0.05
    r_min: float = 1e-8
    r_max: float = 1e4

    def __post_init__(self) -> None:
        if self.window < 2:
            raise ValueError(f"window must be at least 2 innovations, got {self.window}")
        if self.sigmoid_slope <= 0.0 or self.ce_width <= 0.0:
            raise ValueError("sigmoid_slope and ce_width must be positive")
        if not 0.0 < self.gain < 1.0:
            raise ValueError(f"gain must lie in (0, 1) so R stays positive, got {self.gain}")
        if not 0.0 < self.r_min < self.r_max:
            raise ValueError(f"need 0 < r_min < r_max, got {self.r_min}, {self.r_max}")

    @classmethod
    def thesis_literal(cls) -> FuzzyAdaptiveRParams:
        """The thesis's rule signs as printed (NE → decrease, PO → increase); see module doc."""
        return cls(consequents=(-1.0, 0.0, 1.0))


def mismatch_memberships(d: float, params: FuzzyAdaptiveRParams) -> tuple[float, float, float]:
    """Membership degrees (μ_NE, μ_CE, μ_PO) of the normalised mismatch d, each in [0, 1]."""
    a = params.sigmoid_slope
    # Clamp the exponent: d is bounded above by 1 but may be very negative.
    mu_ne = 1.0 / (1.0 + math.exp(min((d - params.ne_centre) / a, 700.0)))
    mu_po = 1.0 / (1.0 + math.exp(min(-(d - params.po_centre) / a, 700.0)))
    mu_ce = math.exp(-((d / params.ce_width) ** 2))
    return mu_ne, mu_ce, mu_po


def fuzzy_correction(d: float, params: FuzzyAdaptiveRParams) -> float:
    """Weighted-average output u = Σ μ_k f_k / Σ μ_k of the three rules."""
    mus = mismatch_memberships(d, params)
    total = sum(mus)
    if total <= 0.0:
        return 0.0
    return sum(mu * f for mu, f in zip(mus, params.consequents, strict=True)) / total


class FuzzyAdaptiveR:
    """Online R for one scalar measurement; call :meth:`update` once per Kalman update."""

    def __init__(self, params: FuzzyAdaptiveRParams, r0: float) -> None:
        if r0 <= 0.0:
            raise ValueError(f"initial R must be positive, got {r0}")
        self.params = params
        self._r = min(max(r0, params.r_min), params.r_max)
        self._innovations: deque[float] = deque(maxlen=params.window)
        self.last_mismatch = 0.0

    @property
    def r(self) -> float:
        """The current measurement covariance (squared measurement unit)."""
        return self._r

    def reset(self, r0: float) -> None:
        self._r = min(max(r0, self.params.r_min), self.params.r_max)
        self._innovations.clear()
        self.last_mismatch = 0.0

    def update(self, innovation: float, s_theoretical: float) -> float:
        """Feed r_i and S_i; return the R to use from the next update on.

        Nothing changes until the window is full, so Ĉ is a proper N-sample average.
        """
        self._innovations.append(innovation)
        if len(self._innovations) < self.params.window or s_theoretical <= 0.0:
            return self._r
        c_hat = sum(r * r for r in self._innovations) / len(self._innovations)
        mismatch = s_theoretical - c_hat
        self.last_mismatch = mismatch
        u = fuzzy_correction(mismatch / s_theoretical, self.params)
        self._r = min(
            max(self._r + self.params.gain * u * self._r, self.params.r_min), self.params.r_max
        )
        return self._r
