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
penalty ``ridge * |theta - prior|**2``, which pulls toward zero or toward given values such as
a hand-tuned network's), keeping each rule's form (constant or linear).

Adaptive step size (``train_gradient_descent(adaptive=True)`` and :func:`train_hybrid`): the
"bold driver" rule. A step that lowers the loss is kept and the next one is ``grow`` times
longer; a step that raises it (or leaves the finite numbers) is undone and the step is
multiplied by ``shrink``. The training loss therefore never rises, and one learning rate
serves inputs of very different scales (forces of 0-20, angles of +-180 deg). With
``keep_order`` a step that would reorder an input's terms along it (by their centres
``c``: a "small" term passing a "large" one) counts as a failed step, so the terms keep
their linguistic meaning.

Hybrid learning (:func:`train_hybrid`, ANFIS's rule, Jang 1993): each epoch a forward pass
fits the consequents by least squares for the current premises, then a backward pass takes
one steepest-descent step on the premises with those consequents; the step is kept when the
loss after re-fitting the consequents is lower. The thesis trains by steepest descent alone
(eqs. 3.8-3.10); least squares for the consequents is the well-known improvement it mentions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
    "train_hybrid",
]

FloatArray = npt.NDArray[np.float64]

# Largest factor by which one gradient step may shrink a width (see the module docstring).
_MAX_SHRINK = 0.01
# Normalised firings below this are treated as 0 by least squares (fit_consequents_...).
_NEGLIGIBLE_FIRING = 1e-12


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
    adaptive: bool = False,
    grow: float = 1.2,
    shrink: float = 0.5,
    keep_order: bool = False,
) -> tuple[TSNetwork, list[float]]:
    """Full-batch steepest descent on the MSE; returns ``(trained net, loss history)``.

    The history has ``epochs + 1`` entries: the loss before each step, then the final loss.
    Raises :class:`TrainingDivergedError` if the loss or a parameter stops being finite.
    With ``adaptive`` the step size follows the bold-driver rule (module docstring):
    ``learning_rate`` is the first step's, a rejected step counts as an epoch, the history
    never rises and nothing diverges; ``keep_order`` (adaptive only) keeps each input's
    terms in order (module docstring).
    """
    if not learning_rate > 0.0:
        raise ValueError(f"learning_rate must be > 0, got {learning_rate}")
    if epochs < 0:
        raise ValueError(f"epochs must be >= 0, got {epochs}")
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    scale = 2.0 / yb.size
    if adaptive:
        _check_bold_driver(grow, shrink)
        return _bold_driver(
            net,
            xb,
            yb,
            learning_rate,
            epochs,
            train_premise,
            train_consequent,
            grow,
            shrink,
            keep_order,
        )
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


def _check_bold_driver(grow: float, shrink: float) -> None:
    if not grow >= 1.0:
        raise ValueError(f"grow must be >= 1, got {grow}")
    if not 0.0 < shrink < 1.0:
        raise ValueError(f"shrink must be in (0, 1), got {shrink}")


def _loss(out: FloatArray, yb: FloatArray) -> float:
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.mean((out - yb) ** 2))


def _bold_driver(
    net: TSNetwork,
    xb: FloatArray,
    yb: FloatArray,
    learning_rate: float,
    epochs: int,
    train_premise: bool,
    train_consequent: bool,
    grow: float,
    shrink: float,
    keep_order: bool,
) -> tuple[TSNetwork, list[float]]:
    """Steepest descent whose step grows after a success and shrinks after a failure."""
    scale = 2.0 / yb.size
    fit = _Fit.of(net, xb, yb)
    if not math.isfinite(fit.loss):
        raise TrainingDivergedError(f"{net.name}: the starting loss is {fit.loss}")
    history = [fit.loss]
    rate = learning_rate
    for _ in range(epochs):
        premise, consequent = _step(
            fit.net, xb, fit.out - yb, fit.w_bar, fit.f, fit.out, rate * scale, train_premise,
            train_consequent,
        )  # fmt: skip
        accepted = False
        ordered = not keep_order or _same_order(net, premise)
        if ordered and np.isfinite(premise).all() and np.isfinite(consequent).all():
            accepted = fit.offer(fit.net.with_parameters(premise, consequent), xb, yb)
        rate = rate * grow if accepted else rate * shrink
        history.append(fit.loss)
    return fit.net, history


@dataclass(slots=True)
class _Fit:
    """The network being trained and its forward pass over the batch (bold driver's state)."""

    net: TSNetwork
    w_bar: FloatArray
    f: FloatArray
    out: FloatArray
    loss: float

    @classmethod
    def of(cls, net: TSNetwork, xb: FloatArray, yb: FloatArray) -> _Fit:
        w_bar, f, out = _compiled.forward(net.compiled, xb)
        return cls(net, w_bar, f, out, _loss(out, yb))

    def offer(self, candidate: TSNetwork, xb: FloatArray, yb: FloatArray) -> bool:
        """Take ``candidate`` if its loss is finite and lower; whether it was taken."""
        tried = _Fit.of(candidate, xb, yb)
        if not (math.isfinite(tried.loss) and tried.loss < self.loss):
            return False
        self.net, self.w_bar, self.f, self.out, self.loss = (
            tried.net, tried.w_bar, tried.f, tried.out, tried.loss
        )  # fmt: skip
        return True


def _centre_order(net: TSNetwork, premise: FloatArray) -> list[tuple[int, ...]]:
    """Per input, the order of its terms along it by their centres ``c`` in ``premise``."""
    out: list[tuple[int, ...]] = []
    pos = 0
    for var in net.inputs:
        centres = []
        for _, mf in var.terms:
            centres.append(premise[pos + (1 if mf.kind == "triangular" else 0)])
            pos += mf.n_params
        out.append(tuple(int(i) for i in np.argsort(centres, kind="stable")))
    return out


def _same_order(net: TSNetwork, premise: FloatArray) -> bool:
    """Whether ``premise`` keeps every input's terms in the order they have in ``net``."""
    return _centre_order(net, premise) == _centre_order(net, net.premise_vector())


def _initial_rate(params: FloatArray, grad: FloatArray, fraction: float) -> float:
    """The rate whose first step moves ``params`` by ``fraction`` of their RMS size."""
    g = float(np.sqrt(np.mean(grad**2))) if grad.size else 0.0
    p = float(np.sqrt(np.mean(params**2))) if params.size else 0.0
    if not (g > 0.0 and math.isfinite(g)):
        return fraction
    return fraction * max(p, 1.0) / g


def train_hybrid(
    net: TSNetwork,
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    epochs: int = 50,
    learning_rate: float | None = None,
    ridge: float = 0.0,
    prior: npt.ArrayLike | None = None,
    grow: float = 1.2,
    shrink: float = 0.5,
    first_step: float = 0.01,
    keep_order: bool = False,
) -> tuple[TSNetwork, list[float]]:
    """ANFIS's hybrid learning (module docstring); returns ``(trained net, loss history)``.

    Each epoch: least squares on the consequents (``ridge`` and ``prior`` as in
    :func:`fit_consequents_least_squares`), then one bold-driver step on the premises. The
    history has ``epochs + 1`` entries, the first after the initial least-squares fit, and
    never rises. ``learning_rate`` is the first premise step's rate; None picks the one
    whose step moves the premise parameters by ``first_step`` of their RMS size;
    ``keep_order`` keeps each input's terms in order (module docstring).
    """
    if epochs < 0:
        raise ValueError(f"epochs must be >= 0, got {epochs}")
    if learning_rate is not None and not learning_rate > 0.0:
        raise ValueError(f"learning_rate must be > 0, got {learning_rate}")
    _check_bold_driver(grow, shrink)
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    scale = 2.0 / yb.size
    fit = _Fit.of(fit_consequents_least_squares(net, xb, yb, ridge, prior), xb, yb)
    if not math.isfinite(fit.loss):
        raise TrainingDivergedError(f"{net.name}: the least-squares fit gave a loss of {fit.loss}")
    history = [fit.loss]
    rate = learning_rate
    for _ in range(epochs):
        error = fit.out - yb
        gradients = _premise_gradients(fit.net, xb, fit.w_bar, fit.f, fit.out)
        grad = scale * np.einsum("bo,bop->p", error, gradients)
        premise = fit.net.premise_vector()
        if rate is None:
            rate = _initial_rate(premise, grad, first_step)
        accepted = False
        with np.errstate(over="ignore", invalid="ignore"):
            stepped = _project(fit.net, premise - rate * grad)
        ordered = not keep_order or _same_order(net, stepped)
        if ordered and np.isfinite(stepped).all():
            moved = fit.net.with_parameters(stepped, fit.net.consequent_vector())
            candidate = fit_consequents_least_squares(moved, xb, yb, ridge, prior)
            accepted = fit.offer(candidate, xb, yb)
        rate = rate * grow if accepted else rate * shrink
        history.append(fit.loss)
    return fit.net, history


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
    net: TSNetwork,
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    ridge: float = 0.0,
    prior: npt.ArrayLike | None = None,
) -> TSNetwork:
    """Best consequents for fixed premises: ``min |y(x) - Y|**2 + ridge * |theta - prior|**2``.

    ``prior`` is a consequent vector (the layout of :meth:`TSNetwork.consequent_vector`;
    default zeros), e.g. the hand-tuned network's: the ridge then pulls toward it, and rules
    the data never fire keep their prior values. Each rule keeps its form (constant or
    linear in the inputs). Under-determined problems get the solution nearest the prior
    (the minimum-norm solution of the normal equations, about the prior).
    """
    if ridge < 0.0:
        raise ValueError(f"ridge must be >= 0, got {ridge}")
    xb, _ = _inputs(net, x)
    yb = _targets(net, y, xb.shape[0])
    w_bar, _, _ = _compiled.forward(net.compiled, xb)
    # Firings below _NEGLIGIBLE_FIRING change no output; flushed to 0 they also keep
    # subnormal numbers (which LAPACK handles a hundred times slower) out of the solve.
    w_bar = np.where(w_bar < _NEGLIGIBLE_FIRING, 0.0, w_bar)
    x_aug = np.hstack([np.ones((xb.shape[0], 1)), xb])
    blocks = [
        w_bar[:, i, None] * x_aug if rule.is_linear else w_bar[:, i, None]
        for i, rule in enumerate(net.rules)
    ]
    widths = [block.shape[1] for block in blocks]
    features = np.hstack(blocks)  # (B, Q) shared by every output
    n_feat = features.shape[1]
    theta0 = np.zeros((n_feat, net.n_outputs))
    if prior is not None:
        theta0 = _to_blocks(net, np.asarray(prior, dtype=np.float64).ravel(), widths)
    # The normal equations, summed by einsum's own loops: a (B, Q) least-squares solve or
    # product through multithreaded BLAS takes 100x longer when the cores are busy, while
    # the (Q, Q) system left is tiny. Directions the data barely excite (singular values
    # below lstsq's cut-off) keep the prior.
    targets = yb - np.einsum("bq,qo->bo", features, theta0)
    gram = np.einsum("bq,br->qr", features, features)
    rhs = np.einsum("bq,bo->qo", features, targets)
    if ridge > 0.0:
        gram = gram + ridge * np.eye(n_feat)
    delta, *_ = np.linalg.lstsq(gram, rhs, rcond=None)  # (Q, O)
    theta = theta0 + delta
    # Reorder from (rule block, output) to the consequent vector's rule -> output layout.
    values: list[float] = []
    pos = 0
    for width in widths:
        for o in range(net.n_outputs):
            values.extend(theta[pos : pos + width, o].tolist())
        pos += width
    return net.with_parameters(net.premise_vector(), np.array(values))


def _to_blocks(net: TSNetwork, vector: FloatArray, widths: list[int]) -> FloatArray:
    """A consequent vector (rule -> output -> coefficients) as the (Q, O) least-squares layout."""
    if vector.size != sum(widths) * net.n_outputs:
        raise ValueError(
            f"{net.name}: prior has {vector.size} values, the consequents "
            f"{sum(widths) * net.n_outputs}"
        )
    out = np.zeros((sum(widths), net.n_outputs))
    pos_vec = 0
    pos_row = 0
    for width in widths:
        for o in range(net.n_outputs):
            out[pos_row : pos_row + width, o] = vector[pos_vec : pos_vec + width]
            pos_vec += width
        pos_row += width
    return out
