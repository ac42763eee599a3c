"""Pure-Python evaluation for small networks.

For a handful of rules, the fixed cost of each numpy call (about half a microsecond) outweighs
the arithmetic, so a plain loop over ``math`` functions is faster than the array kernel in
:mod:`core.fuzzy._compiled`. Which path a network takes is decided once, when it is built,
from its size (:func:`is_small`); both compute the same log-space product T-norm and agree to
rounding (a test checks it).

Only the fast path for one in-range, NaN-free sample lives here; everything else (batches,
underflow fallback, NaN) goes through the array kernel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from core.fuzzy.membership import MembershipFunction

#: Largest cost estimate (see :func:`is_small`) served by the Python loop. Measured with
#: ``timeit`` against the array kernel (about 6 us flat for constant consequents, 8 us for
#: linear ones): the loop costs roughly 0.35 us per rule plus 0.1 us per term and per
#: consequent number, so it wins up to about 15 rules with one or two outputs.
SMALL_NETWORK_WORK = 50

_GAUSSIAN, _SIGMOID, _TRIANGULAR = 0, 1, 2


@dataclass(frozen=True, slots=True)
class SmallNetwork:
    """Terms and rules as tuples of floats, ready for a Python loop.

    ``terms[t] = (kind, input, p0 .. p5)``: gaussian/sigmoid ``(centre, scale)`` with
    ``scale = 1/a`` (gaussian) or ``-1/a`` (sigmoid), so ``-log mu`` is ``z**2`` or
    ``softplus(z)`` of ``z = (x - centre) * scale``; triangular ``(left, rise_scale,
    rise_offset, right, fall_scale, fall_offset)``. ``rules[i] = (used terms, coefficient rows
    per output (bias, c_1 .. c_n))``.
    """

    terms: tuple[tuple[int, int, float, float, float, float, float, float], ...]
    rules: tuple[tuple[tuple[int, ...], tuple[tuple[float, ...], ...]], ...]
    n_outputs: int
    is_linear: bool
    floor: float


def is_small(n_rules: int, used_terms: int, n_outputs: int, n_coefficients: int) -> bool:
    """Whether the Python loop is expected to beat the array kernel for this size.

    ``used_terms`` counts memberships over all rules, ``n_coefficients`` the numbers per
    rule and output (1 for a constant consequent, ``n_inputs + 1`` for a linear one).
    """
    work = n_rules * (1 + n_outputs * n_coefficients) + used_terms
    return work <= SMALL_NETWORK_WORK


def build(
    mfs: Sequence[MembershipFunction],
    input_of_term: Sequence[int],
    rule_terms: Sequence[Sequence[int]],
    coef: Sequence[Sequence[Sequence[float]]],
    is_linear: bool,
    floor: float,
) -> SmallNetwork:
    terms = []
    for mf, k in zip(mfs, input_of_term, strict=True):
        if mf.kind == "triangular":
            left, mid, right = mf.params
            rise_s, rise_o = (0.0, 1.0) if left == mid else (1.0 / (mid - left), 0.0)
            fall_s, fall_o = (0.0, 1.0) if mid == right else (1.0 / (right - mid), 0.0)
            terms.append((_TRIANGULAR, int(k), left, rise_s, rise_o, right, fall_s, fall_o))
        else:
            c, a = mf.params
            kind = _GAUSSIAN if mf.kind == "gaussian" else _SIGMOID
            scale = (1.0 if kind == _GAUSSIAN else -1.0) / a
            terms.append((kind, int(k), c, scale, 0.0, 0.0, 0.0, 0.0))
    rules = tuple(
        (tuple(int(t) for t in used), tuple(tuple(float(v) for v in row) for row in rows))
        for used, rows in zip(rule_terms, coef, strict=True)
    )
    return SmallNetwork(tuple(terms), rules, len(coef[0]), is_linear, floor)


def evaluate(net: SmallNetwork, x: list[float]) -> tuple[tuple[float, ...], float]:
    """``(y, total raw firing)`` for one sample; the caller handles a total that underflows."""
    exp, log1p, log = math.exp, math.log1p, math.log
    neg_log: list[float] = []
    for kind, k, p0, p1, p2, p3, p4, p5 in net.terms:
        v = x[k]
        if kind == _TRIANGULAR:
            mu = min((v - p0) * p1 + p2, (p3 - v) * p4 + p5)
            neg_log.append(-log(mu if mu > net.floor else net.floor))
        else:
            z = (v - p0) * p1
            if kind == _GAUSSIAN:
                neg_log.append(z * z)
            else:  # softplus(z), written so exp never overflows
                neg_log.append(z + log1p(exp(-z)) if z > 0.0 else log1p(exp(z)))
    total = 0.0
    acc = [0.0] * net.n_outputs
    for used, rows in net.rules:
        s = 0.0
        for t in used:
            s += neg_log[t]
        w = exp(-s)
        total += w
        if net.is_linear:
            for o, row in enumerate(rows):
                f = row[0]
                for c, v in zip(row[1:], x, strict=True):
                    f += c * v
                acc[o] += w * f
        else:
            for o, row in enumerate(rows):
                acc[o] += w * row[0]
    if not total > 0.0:
        return tuple(acc), total
    return tuple(a / total for a in acc), total
