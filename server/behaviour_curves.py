"""Membership functions as the console draws them: sampled curves, shared x per input.

A behaviour's sets (hand-tuned and learned, :mod:`server.behaviour_sets`) are drawn on one
chart per input, so they are sampled at the same points: ``SAMPLES`` points evenly spread
over the span where any set's terms change (a gaussian ``c ± 2.5 a``, a sigmoid ``c ± 5 |a|``,
a triangle ``[l, r]`` and a tenth of its width beyond). The values come from the networks'
own membership functions (:class:`core.fuzzy.MembershipFunction`), so the page draws exactly
what the navigator computes; they are rounded to 4 decimals (a chart's pixel is coarser).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from core.fuzzy import MembershipFunction, TSNetwork

__all__ = ["SAMPLES", "input_samples", "term_curves", "term_span"]

SAMPLES = 81
_GAUSSIAN_SPAN = 2.5  # widths: mu = exp(-6.25) ~ 0.002 at the ends
_SIGMOID_SPAN = 5.0  # slopes: mu from 0.007 to 0.993
_TRIANGLE_MARGIN = 0.1  # of the triangle's width, each side


def term_span(mf: MembershipFunction) -> tuple[float, float]:
    """Where ``mf`` changes, in its input's unit (module docstring)."""
    if mf.kind == "gaussian":
        c, a = mf.params
        return c - _GAUSSIAN_SPAN * a, c + _GAUSSIAN_SPAN * a
    if mf.kind == "sigmoid":
        c, a = mf.params
        half = _SIGMOID_SPAN * abs(a)
        return c - half, c + half
    left, _centre, right = mf.params
    pad = _TRIANGLE_MARGIN * (right - left)
    return left - pad, right + pad


def input_samples(networks: Sequence[TSNetwork], k: int, samples: int = SAMPLES) -> list[float]:
    """``samples`` points over the span of input ``k``'s terms in every network."""
    spans = [term_span(mf) for net in networks for _label, mf in net.inputs[k].terms]
    lo = min(s[0] for s in spans)
    hi = max(s[1] for s in spans)
    if not hi > lo:
        lo, hi = lo - 1.0, hi + 1.0
    return [float(round(x, 6)) for x in np.linspace(lo, hi, samples)]


def term_curves(
    net: TSNetwork, k: int, x: Sequence[float]
) -> list[tuple[str, str, list[float], list[float]]]:
    """Per term of input ``k``: (label, kind, params, membership at ``x``)."""
    xs = np.asarray(x, dtype=np.float64)
    out: list[tuple[str, str, list[float], list[float]]] = []
    for label, mf in net.inputs[k].terms:
        mu = np.round(np.asarray(mf(xs), dtype=np.float64), 4)
        out.append((label, mf.kind, list(mf.params), [float(v) for v in mu]))
    return out
