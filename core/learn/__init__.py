"""Behaviours learned from demonstrations (``nfnav train``; the README's *Learning*).

The thesis trained its neuro-fuzzy behaviours from input-output pairs by steepest descent
(3.2); here the pairs come from recordings (:mod:`core.record`) of runs in which an operator,
or a scripted expert, drove while BBFH computed alongside:

* :mod:`core.learn.demos`: :func:`load_demos` takes, from the cycles marked as a
  demonstration for a behaviour in which the navigator was overridden, that behaviour
  network's inputs (``/nav/behaviour_inputs``) and the command sent (``/cmd``) in the
  network's output units (:mod:`core.learn.targets`); :func:`time_block_split` holds out
  whole blocks of time;
* :mod:`core.learn.fit`: :func:`fit_network` fits from the hand-tuned network by least
  squares, steepest descent or ANFIS's hybrid rule (:mod:`core.fuzzy.training`);
  :func:`train_from_demos` is the whole of ``nfnav train``;
* :mod:`core.learn.fit_report`: :class:`FitReport`, the fit and its error a learned file
  carries under ``"fit"``, and :func:`read_network_document`;
* :mod:`core.learn.expert`: :class:`ScriptedExpert` drives a behaviour from the simulator's
  true map, and :func:`record_expert_demo` records it as a demonstration;
* :mod:`core.bench.learn_bench` measures learned networks against the hand-tuned ones.

A learned network is an ordinary network file (``nfnav-ts``, :mod:`core.fuzzy.io`):
``nfnav run --behaviour-params NAME=FILE`` and
:func:`core.nav.behaviour_params.apply_behaviour_params` put it in a navigator.
"""

from core.learn.demos import DemoSet, load_demos, time_block_split
from core.learn.errors import DemoError
from core.learn.expert import (
    EXPERT_BEHAVIOURS,
    ExpertParams,
    ScriptedExpert,
    TrueGeometry,
    locked_bbfh,
    record_expert_demo,
    wall_distance_m,
)
from core.learn.fit import (
    METHODS,
    FitParams,
    FitResult,
    Method,
    TrainConfig,
    TrainResult,
    fit_network,
    output_rmse,
    train_from_demos,
)
from core.learn.fit_report import FitReport, read_network_document
from core.learn.targets import ActuatorModel, CommandInverse, TargetParams

__all__ = [
    "EXPERT_BEHAVIOURS",
    "METHODS",
    "ActuatorModel",
    "CommandInverse",
    "DemoError",
    "DemoSet",
    "ExpertParams",
    "FitParams",
    "FitReport",
    "FitResult",
    "Method",
    "ScriptedExpert",
    "TargetParams",
    "TrainConfig",
    "TrainResult",
    "TrueGeometry",
    "fit_network",
    "load_demos",
    "locked_bbfh",
    "output_rmse",
    "read_network_document",
    "record_expert_demo",
    "time_block_split",
    "train_from_demos",
    "wall_distance_m",
]
