"""Fitting a behaviour network to demonstrations, and the whole of ``nfnav train``.

:func:`fit_network` starts from a network (the hand-tuned one) and fits it to training
pairs with one of three methods of :mod:`core.fuzzy.training`:

``lse``
    least squares on the consequents, premises (membership functions) kept;
``gradient``
    steepest descent on premises and consequents together (the thesis's rule, eqs.
    3.8-3.10), its step size adapted by the bold-driver rule;
``hybrid``
    ANFIS's alternation: least squares on the consequents, then a steepest-descent step on
    the premises, every epoch.

Least squares has a ridge toward the starting network's consequents (``ridge_per_sample``
x the number of pairs): rules the demonstrations never fire keep their hand-tuned values
instead of collapsing to zero, and rarely fired ones move only as far as their data
supports. The first gradient step moves the parameters by ``first_step`` of their RMS size
(the step then adapts), so one setting serves networks in degrees and in forces.

:func:`train_from_demos` is ``nfnav train``: load the pairs (:func:`core.learn.load_demos`),
hold out whole blocks of time (:func:`core.learn.time_block_split`), fit, and report the
RMSE of every output in its own unit on the training and the held-out pairs, before
(the starting network) and after.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from core.fuzzy import TSNetwork, output_gradients, train_gradient_descent
from core.fuzzy.training import fit_consequents_least_squares, train_hybrid
from core.learn.demos import DemoSet, load_demos, time_block_split
from core.learn.errors import DemoError
from core.learn.fit_report import FitReport
from core.types import FloatArray

__all__ = [
    "METHODS",
    "FitParams",
    "FitResult",
    "Method",
    "TrainConfig",
    "TrainResult",
    "fit_network",
    "output_rmse",
    "train_from_demos",
]

Method = Literal["lse", "gradient", "hybrid"]
METHODS: tuple[Method, ...] = ("lse", "gradient", "hybrid")


@dataclass(frozen=True, slots=True)
class FitParams:
    """How :func:`fit_network` fits (module docstring). ``epochs`` for ``gradient`` and
    ``hybrid``; ``ridge_per_sample`` x the number of pairs is the least-squares ridge toward
    the starting consequents; ``first_step`` the share of the parameters' RMS size the first
    gradient step moves them by; ``keep_order`` keeps each input's terms in their order
    along it (a "small" term never passes a "large" one)."""

    method: Method = "hybrid"
    epochs: int = 100
    ridge_per_sample: float = 1e-3
    first_step: float = 0.01
    keep_order: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.epochs < 0:
            raise ValueError(f"epochs must be >= 0, got {self.epochs}")
        if self.ridge_per_sample < 0.0:
            raise ValueError(f"ridge_per_sample must be >= 0, got {self.ridge_per_sample}")
        if not self.first_step > 0.0:
            raise ValueError(f"first_step must be > 0, got {self.first_step}")


@dataclass(frozen=True, slots=True)
class FitResult:
    """The fitted ``network`` and the training loss (MSE over outputs) per epoch."""

    network: TSNetwork
    method: Method
    history: tuple[float, ...]


def output_rmse(net: TSNetwork, x: FloatArray, y: FloatArray) -> list[float]:
    """RMSE of each output over the pairs, in the output's unit (NaN without pairs)."""
    if x.shape[0] == 0:
        return [math.nan] * net.n_outputs
    error = net.evaluate(x) - y
    return [float(v) for v in np.sqrt(np.mean(error**2, axis=0))]


def _gradient_rate(net: TSNetwork, x: FloatArray, y: FloatArray, fraction: float) -> float:
    """The rate whose first steepest-descent step moves all parameters by ``fraction`` of
    their RMS size."""
    d_premise, d_consequent = output_gradients(net, x)
    error = net.evaluate(x) - y
    scale = 2.0 / y.size
    grad = np.concatenate(
        [
            scale * np.einsum("bo,bop->p", error, d_premise),
            scale * np.einsum("bo,bop->p", error, d_consequent),
        ]
    )
    theta = np.concatenate([net.premise_vector(), net.consequent_vector()])
    g = float(np.sqrt(np.mean(grad**2)))
    size = max(float(np.sqrt(np.mean(theta**2))), 1.0)
    return fraction * size / g if g > 0.0 and math.isfinite(g) else fraction


def fit_network(
    start: TSNetwork, x: FloatArray, y: FloatArray, params: FitParams | None = None
) -> FitResult:
    """``start`` fitted to the pairs ``(x, y)`` by ``params.method`` (module docstring)."""
    p = params or FitParams()
    if x.shape[0] == 0:
        raise DemoError("no training pairs to fit")
    prior = start.consequent_vector()
    ridge = p.ridge_per_sample * x.shape[0]
    if p.method == "lse":
        net = fit_consequents_least_squares(start, x, y, ridge=ridge, prior=prior)
        before = float(np.mean((start.evaluate(x) - y) ** 2))
        after = float(np.mean((net.evaluate(x) - y) ** 2))
        return FitResult(net, p.method, (before, after))
    if p.method == "gradient":
        rate = _gradient_rate(start, x, y, p.first_step)
        net, history = train_gradient_descent(
            start, x, y, learning_rate=rate, epochs=p.epochs, adaptive=True,
            keep_order=p.keep_order,
        )  # fmt: skip
        return FitResult(net, p.method, tuple(history))
    net, history = train_hybrid(
        start, x, y, epochs=p.epochs, ridge=ridge, prior=prior, first_step=p.first_step,
        keep_order=p.keep_order,
    )  # fmt: skip
    return FitResult(net, p.method, tuple(history))


@dataclass(frozen=True, slots=True)
class TrainConfig:
    """``nfnav train``'s settings: the behaviour, the held-out share of time blocks of
    ``block_s`` (with ``guard_s`` dropped around them), the seed that draws them, and the
    fit."""

    behaviour: str
    holdout: float = 0.2
    seed: int = 0
    block_s: float = 10.0
    guard_s: float = 1.0
    fit: FitParams = field(default_factory=FitParams)


@dataclass(frozen=True, slots=True)
class TrainResult:
    """What :func:`train_from_demos` did: the learned ``network``, the pairs, how many
    trained and were held out, and the RMSE per output (``rmse[part][when]``, part
    ``train`` / ``held_out``, when ``before`` / ``after``)."""

    network: TSNetwork
    start: TSNetwork
    start_source: str
    demos: DemoSet
    n_train: int
    n_held_out: int
    fit: FitResult
    rmse: dict[str, dict[str, list[float]]]
    config: TrainConfig

    def to_json(self) -> dict[str, object]:
        """A JSON-ready summary (``nfnav train --json``)."""

        def rounded(values: list[float]) -> list[float | None]:
            return [None if not math.isfinite(v) else round(v, 4) for v in values]

        return {
            "behaviour": self.config.behaviour,
            "method": self.fit.method,
            "files": list(self.demos.files),
            "pairs": len(self.demos),
            "demo_s": round(self.demos.duration_s, 1),
            "train_pairs": self.n_train,
            "held_out_pairs": self.n_held_out,
            "skipped": dict(self.demos.skipped),
            "notes": list(self.demos.notes),
            "outputs": list(self.network.outputs),
            "rmse": {
                part: {when: rounded(v) for when, v in values.items()}
                for part, values in self.rmse.items()
            },
            "epochs": max(0, len(self.fit.history) - 1),
            "start": self.start_source,
            "holdout": self.config.holdout,
            "seed": self.config.seed,
        }

    def fit_report(self) -> FitReport:
        """What the learned network's file says about its fit (``"fit"``,
        :mod:`core.learn.fit_report`): the method, the demonstrations and the RMSE per
        output before and after, non-finite values (no pairs) as ``None``."""

        def finite(values: list[float]) -> tuple[float | None, ...]:
            return tuple(round(v, 6) if math.isfinite(v) else None for v in values)

        return FitReport(
            method=self.fit.method,
            outputs=tuple(self.network.outputs),
            rmse={
                part: {when: finite(v) for when, v in values.items()}
                for part, values in self.rmse.items()
            },
            pairs=len(self.demos),
            train_pairs=self.n_train,
            held_out_pairs=self.n_held_out,
            demo_s=round(self.demos.duration_s, 1),
            epochs=max(0, len(self.fit.history) - 1),
            holdout=self.config.holdout,
            seed=self.config.seed,
            demos=tuple(Path(f).name for f in self.demos.files),
        )


def _describe(result: TrainResult) -> str:
    def fmt(values: list[float]) -> str:
        return ", ".join(
            f"{o} {v:.3g}" for o, v in zip(result.network.outputs, values, strict=True)
        )

    held = result.rmse["held_out"]
    return (
        f"Learned by nfnav train ({result.fit.method}) from {result.demos.duration_s:.0f} s of "
        f"demonstrations ({len(result.demos)} cycles in {len(result.demos.files)} file(s): "
        f"{', '.join(Path(f).name for f in result.demos.files)}), starting from "
        f"{result.start_source} (version {result.start.version}); held-out RMSE before "
        f"{fmt(held['before'])}, after {fmt(held['after'])}. The starting network's comment: "
        f"{result.start.comment}"
    )


def train_from_demos(
    paths: Sequence[str | Path],
    config: TrainConfig,
    start: TSNetwork | None = None,
    start_source: str = "",
    bbfh_params: Any = None,
) -> TrainResult:
    """Load, split, fit and report (module docstring); ``start`` defaults to the hand-tuned
    network of ``bbfh_params`` (default ``bbfh.json``). The learned network keeps the
    starting one's name, inputs, outputs and rules, with its version one higher and a
    comment saying how it was made."""
    from core.fuzzy import load_network
    from core.nav.params import load_bbfh_params

    params = bbfh_params if bbfh_params is not None else load_bbfh_params()
    if start is None:
        if config.behaviour not in params.behaviour_files:
            raise DemoError(
                f"unknown behaviour {config.behaviour!r}: choose one of "
                f"{', '.join(n for n in params.behaviour_files if n != 'arbiter')}"
            )
        path = params.behaviour_files[config.behaviour]
        start = load_network(path)
        start_source = start_source or f"the hand-tuned {Path(path).name}"
    demos = load_demos(paths, config.behaviour, start, bbfh_params=params)
    train_idx, held_idx = time_block_split(
        demos, config.holdout, config.seed, config.block_s, config.guard_s
    )
    if train_idx.size == 0:
        raise DemoError("every pair fell in the held-out part or its guard: lower --holdout")
    x_tr, y_tr = demos.x[train_idx], demos.y[train_idx]
    x_ho, y_ho = demos.x[held_idx], demos.y[held_idx]
    fit = fit_network(start, x_tr, y_tr, config.fit)
    rmse = {
        "train": {
            "before": output_rmse(start, x_tr, y_tr),
            "after": output_rmse(fit.network, x_tr, y_tr),
        },
        "held_out": {
            "before": output_rmse(start, x_ho, y_ho),
            "after": output_rmse(fit.network, x_ho, y_ho),
        },
    }
    provisional = TrainResult(
        fit.network, start, start_source or start.name, demos, int(train_idx.size),
        int(held_idx.size), fit, rmse, config,
    )  # fmt: skip
    learned = TSNetwork(
        start.name,
        fit.network.inputs,
        fit.network.outputs,
        fit.network.rules,
        comment=_describe(provisional),
        version=start.version + 1,
    )
    return TrainResult(
        learned, start, provisional.start_source, demos, provisional.n_train,
        provisional.n_held_out, fit, rmse, config,
    )  # fmt: skip
