"""Training of Takagi-Sugeno networks: analytic gradients, steepest descent, least squares.

Notation (see :mod:`core.fuzzy.network` for the layers and the parameter layout): samples
``b``, rules ``i``, outputs ``o``, terms ``t``; ``w_bar[b, i]`` normalised firing, ``f[b, i, o]``
rule outputs, ``y[b, o] = sum_i w_bar f``. Derivatives used:

* premise parameter ``theta`` of term ``t`` (a rule's firing is a product, so its log is a
  sum and ``d w_i / d theta = w_i * I[i, t] * d log mu_t / d theta``)::

      d y_o / d theta = (d log mu_t / d theta) * sum_i I[i, t] * w_bar_i * (f_io - y_o)

* constant consequent ``f_io``: ``d y_o / d f_io = w_bar_i``; linear consequent
  ``(b_io, c_io1 .. c_ion)``: ``d y_o / d (.) = w_bar_i * (1, x_1 .. x_n)``.

The cost is the mean squared error over samples and outputs,
``J = mean_{b,o} (y_bo - Y_bo)**2``, and steepest descent updates every trained parameter as
``theta <- theta - eta * dJ/dtheta`` (thesis eqs. 3.8-3.10), full batch, once per epoch.
After each step the membership parameters are projected back to valid shapes (a width may
shrink at most 100-fold per step and never change sign; triangles keep ``l <= c <= r`` and
their shoulders), so a large step cannot produce an invalid network.

Least squares: with the premise fixed, ``y`` is linear in the consequent parameters, so
:func:`fit_consequents_least_squares` solves for all of them at once (optionally with a ridge
penalty ``ridge * |theta|**2``), keeping each rule's form (constant or linear).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from core.fuzzy import _compiled
from core.fuzzy.errors import TrainingDivergedError
from core.fuzzy.membership import MembershipFunction
from core.fuzzy.network import TSNetwork

__all__ = [
    "fit_consequents_least_squares",
    "mean_squared_error",
    "output_gradients",
    "train_gradient_descent",
]

FloatArray = npt.NDArray[np.float64]

# Largest factor by which one gradient step may shrink a width (see the module docstring).
_MAX_SHRINK = 0.01


def _inputs(net: TSNetwork, x: npt.ArrayLike) -> tuple[FloatArray, bool]:
    xa = np.asarray(x, dtype=np.float64)
    if xa.ndim not in (1, 2) or xa.shape[-1] != net.n_inputs:
        raise ValueError(
            f"{net.name}: expected inputs of shape (batch, {net.n_inputs}) or "
            f"({net.n_inputs},), got {xa.shape}"
        )
    if not np.isfinite(xa).all():
        raise ValueError(f"{net.name}: training inputs must be finite")
    return (xa, False) if xa.ndim == 2 else (xa[None, :], True)


def _targets(net: TSNetwork, y: npt.ArrayLike, batch: int) -> FloatArray:
    ya = np.asarray(y, dtype=np.float64)
    if ya.ndim == 1 and net.n_outputs == 1:
        ya = ya[:, None]
    if ya.shape != (batch, net.n_outputs):
        raise ValueError(
            f"{net.name}: expected targets of shape ({batch}, {net.n_outputs}) for outputs "
            f"{list(net.outputs)}, got {ya.shape}"
        )
    if not np.isfinite(ya).all():
        raise ValueError(f"{net.name}: training targets must be finite")
    return ya


def mean_squared_error(net: TSNetwork, x: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """``J = mean over samples and outputs of (net(x) - y)**2``."""
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    return float(np.mean((net.evaluate(xb) - yb) ** 2))


def output_gradients(net: TSNetwork, x: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Analytic ``(d y / d premise, d y / d consequent)``.

    For ``x`` of shape (B, n_inputs) the arrays have shapes (B, n_outputs, n_premise) and
    (B, n_outputs, n_consequent); for a single sample (n_inputs,) the batch axis is dropped.
    Parameter order is that of :meth:`TSNetwork.premise_vector` and
    :meth:`TSNetwork.consequent_vector`.
    """
    xb, single = _inputs(net, x)
    c = net.compiled
    w_bar, f, y = _compiled.forward(c, xb)
    d_premise = _premise_gradients(net, xb, w_bar, f, y)
    d_consequent = _consequent_gradients(net, xb, w_bar)
    if single:
        return d_premise[0], d_consequent[0]
    return d_premise, d_consequent


def _premise_gradients(
    net: TSNetwork, xb: FloatArray, w_bar: FloatArray, f: FloatArray, y: FloatArray
) -> FloatArray:
    c = net.compiled
    xc = _compiled.clamp(c, xb)
    spread = w_bar[:, :, None] * (f - y[:, None, :])  # (B, R, O)
    per_term = np.einsum("bro,rt->bot", spread, c.incidence)  # (B, O, T)
    columns = []
    for t, mf in enumerate(c.terms.mfs):
        d_log = mf.log_gradient(xc[:, c.terms.input_of_term[t]])  # (B, n_params)
        columns.append(per_term[:, :, t, None] * d_log[:, None, :])
    return np.concatenate(columns, axis=-1)


def _consequent_gradients(net: TSNetwork, xb: FloatArray, w_bar: FloatArray) -> FloatArray:
    batch, n_out, width = xb.shape[0], net.n_outputs, net.n_inputs + 1
    x_aug = np.hstack([np.ones((batch, 1)), xb])
    n_cons = sum(n_out * (width if r.is_linear else 1) for r in net.rules)
    grad = np.zeros((batch, n_out, n_cons))
    pos = 0
    for i, rule in enumerate(net.rules):
        for o in range(n_out):
            if rule.is_linear:
                grad[:, o, pos : pos + width] = w_bar[:, i, None] * x_aug
                pos += width
            else:
                grad[:, o, pos] = w_bar[:, i]
                pos += 1
    return grad


def train_gradient_descent(
    net: TSNetwork,
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    learning_rate: float = 0.01,
    epochs: int = 100,
    train_premise: bool = True,
    train_consequent: bool = True,
) -> tuple[TSNetwork, list[float]]:
    """Full-batch steepest descent on the MSE; returns ``(trained net, loss history)``.

    The history has ``epochs + 1`` entries: the loss before each step, then the final loss.
    Raises :class:`TrainingDivergedError` if the loss or a parameter stops being finite.
    """
    if not learning_rate > 0.0:
        raise ValueError(f"learning_rate must be > 0, got {learning_rate}")
    if epochs < 0:
        raise ValueError(f"epochs must be >= 0, got {epochs}")
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    scale = 2.0 / yb.size
    history: list[float] = []
    current = net
    for epoch in range(epochs + 1):
        w_bar, f, out = _compiled.forward(current.compiled, xb)
        error = out - yb
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
            loss = float(np.mean(error**2))
        if not math.isfinite(loss):
            raise TrainingDivergedError(
                f"{net.name}: loss became {loss} at epoch {epoch}; "
                f"lower the learning rate (now {learning_rate})"
            )
        history.append(loss)
        if epoch == epochs:
            break
        rate = learning_rate * scale
        premise, consequent = _step(
            current, xb, error, w_bar, f, out, rate, train_premise, train_consequent
        )
        if not (np.isfinite(premise).all() and np.isfinite(consequent).all()):
            raise TrainingDivergedError(
                f"{net.name}: parameters became non-finite at epoch {epoch}; "
                f"lower the learning rate (now {learning_rate})"
            )
        current = current.with_parameters(premise, consequent)
    return current, history


def _step(
    net: TSNetwork,
    xb: FloatArray,
    error: FloatArray,
    w_bar: FloatArray,
    f: FloatArray,
    out: FloatArray,
    rate: float,
    train_premise: bool,
    train_consequent: bool,
) -> tuple[FloatArray, FloatArray]:
    """One steepest-descent update; ``rate`` already includes the MSE's 2 / (B * O)."""
    premise = net.premise_vector()
    consequent = net.consequent_vector()
    # Huge learning rates overflow to inf here; the caller turns that into an error.
    with np.errstate(over="ignore", invalid="ignore"):
        if train_premise:
            grad = _premise_gradients(net, xb, w_bar, f, out)
            premise = _project(net, premise - rate * np.einsum("bo,bop->p", error, grad))
        if train_consequent:
            grad = _consequent_gradients(net, xb, w_bar)
            consequent = consequent - rate * np.einsum("bo,bop->p", error, grad)
    return premise, consequent


def _project(net: TSNetwork, premise: FloatArray) -> FloatArray:
    """Map stepped membership parameters back to valid ones (module docstring)."""
    out = premise.copy()
    pos = 0
    for mf in (mf for var in net.inputs for _, mf in var.terms):
        new = out[pos : pos + mf.n_params]
        out[pos : pos + mf.n_params] = _project_one(mf, new)
        pos += mf.n_params
    return out


def _project_one(mf: MembershipFunction, new: FloatArray) -> FloatArray:
    old = np.array(mf.params)
    if mf.kind in ("gaussian", "sigmoid"):
        a_old, a_new = old[1], new[1]
        if a_new * a_old <= 0.0 or abs(a_new) < _MAX_SHRINK * abs(a_old):
            new = np.array([new[0], _MAX_SHRINK * a_old])
        return new
    left, mid, right = new
    if old[0] == old[1]:  # a left shoulder stays a shoulder
        left = mid
    if old[1] == old[2]:
        right = mid
    left, mid, right = sorted((left, mid, right))
    if not left < right:
        return old
    return np.array([left, mid, right])


def fit_consequents_least_squares(
    net: TSNetwork, x: npt.ArrayLike, y: npt.ArrayLike, ridge: float = 0.0
) -> TSNetwork:
    """Best consequents for fixed premises: ``min |y(x) - Y|**2 + ridge * |theta|**2``.

    Each rule keeps its form (constant or linear in the inputs). Under-determined problems get
    the minimum-norm solution (``numpy.linalg.lstsq``).
    """
    if ridge < 0.0:
        raise ValueError(f"ridge must be >= 0, got {ridge}")
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    w_bar, _, _ = _compiled.forward(net.compiled, xb)
    x_aug = np.hstack([np.ones((xb.shape[0], 1)), xb])
    blocks = [
        w_bar[:, i, None] * x_aug if rule.is_linear else w_bar[:, i, None]
        for i, rule in enumerate(net.rules)
    ]
    features = np.hstack(blocks)  # (B, Q) shared by every output
    targets = yb
    if ridge > 0.0:
        n_feat = features.shape[1]
        features = np.vstack([features, math.sqrt(ridge) * np.eye(n_feat)])
        targets = np.vstack([yb, np.zeros((n_feat, net.n_outputs))])
    theta, *_ = np.linalg.lstsq(features, targets, rcond=None)  # (Q, O)
    # Reorder from (rule block, output) to the consequent vector's rule -> output layout.
    values: list[float] = []
    pos = 0
    for block in blocks:
        width = block.shape[1]
        for o in range(net.n_outputs):
            values.extend(theta[pos : pos + width, o].tolist())
        pos += width
    return net.with_parameters(net.premise_vector(), np.array(values))
