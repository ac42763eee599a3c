"""How a learned network was fitted: the ``"fit"`` object ``nfnav train`` writes beside it.

A learned network file (``nfnav-ts``, :mod:`core.fuzzy.io`) carries, under ``"fit"``::

    {"method": "hybrid", "outputs": ["turn_deg"],
     "rmse": {"train": {"before": [4.1], "after": [2.3]},
              "held_out": {"before": [4.4], "after": [2.9]}},
     "pairs": 590, "train_pairs": 450, "held_out_pairs": 120, "demo_s": 59.0,
     "epochs": 100, "holdout": 0.2, "seed": 0, "demos": ["wf.mcap"]}

``rmse`` is each output's RMSE in its own unit (``outputs`` order) on the training and the
held-out pairs, before (the starting network) and after the fit; ``null`` where there were
no pairs. Only ``method``, ``outputs`` and ``rmse`` are required (a hand-made report may
leave the rest out). Inference ignores the object; the console shows it beside the network
so that an operator sees how well a file learned before driving on it.

:func:`read_network_document` reads a whole file's JSON into the network and its report
(``None`` for a network nobody fitted, such as a hand-tuned one), every problem a
:class:`~core.fuzzy.FuzzyConfigError` naming the field (``fit.rmse.held_out.after[0]: ...``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from core.fuzzy import FuzzyConfigError, TSNetwork, network_from_dict

__all__ = ["FitReport", "read_network_document"]

_PARTS = ("train", "held_out")
_WHEN = ("before", "after")
_COUNTS = ("pairs", "train_pairs", "held_out_pairs", "epochs")
_KEYS = ("method", "outputs", "rmse", *_COUNTS, "demo_s", "holdout", "seed", "demos")

Rmse = tuple[float | None, ...]


@dataclass(frozen=True, slots=True)
class FitReport:
    """The ``"fit"`` object of a learned network file (module docstring); ``rmse[part][when]``
    with part ``train`` / ``held_out`` and when ``before`` / ``after``, one value per output
    (``None``: no pairs)."""

    method: str
    outputs: tuple[str, ...]
    rmse: Mapping[str, Mapping[str, Rmse]]
    pairs: int | None = None
    train_pairs: int | None = None
    held_out_pairs: int | None = None
    demo_s: float | None = None
    epochs: int | None = None
    holdout: float | None = None
    seed: int | None = None
    demos: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        """The JSON-ready object (optional fields left out when unknown)."""
        out: dict[str, object] = {
            "method": self.method,
            "outputs": list(self.outputs),
            "rmse": {p: {w: list(self.rmse[p][w]) for w in _WHEN} for p in _PARTS},
        }
        for key in (*_COUNTS, "demo_s", "holdout", "seed"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        if self.demos:
            out["demos"] = list(self.demos)
        return out

    @classmethod
    def from_dict(cls, data: object, outputs: Sequence[str] | None = None) -> FitReport:
        """Read and check a ``"fit"`` object; with ``outputs`` (the network's) its outputs
        must be those. :class:`FuzzyConfigError` naming the field otherwise."""
        obj = _mapping(data, "fit")
        unknown = [k for k in obj if k not in _KEYS]
        if unknown:
            raise FuzzyConfigError(
                f"fit: unknown key {unknown[0]!r} (expected some of: {', '.join(_KEYS)})"
            )
        for key in ("method", "outputs", "rmse"):
            if key not in obj:
                raise FuzzyConfigError(f"fit: missing required key {key!r}")
        method = obj["method"]
        if not isinstance(method, str) or not method:
            raise FuzzyConfigError(f"fit.method: expected a non-empty string, got {method!r}")
        names = _strings(obj["outputs"], "fit.outputs")
        if outputs is not None and list(names) != list(outputs):
            raise FuzzyConfigError(
                f"fit.outputs: {list(names)} are not the network's outputs {list(outputs)}"
            )
        rmse_obj = _mapping(obj["rmse"], "fit.rmse")
        rmse: dict[str, dict[str, Rmse]] = {}
        for part in _PARTS:
            if part not in rmse_obj:
                raise FuzzyConfigError(f"fit.rmse: missing required key {part!r}")
            when_obj = _mapping(rmse_obj[part], f"fit.rmse.{part}")
            rmse[part] = {}
            for when in _WHEN:
                if when not in when_obj:
                    raise FuzzyConfigError(f"fit.rmse.{part}: missing required key {when!r}")
                rmse[part][when] = _errors(when_obj[when], f"fit.rmse.{part}.{when}", len(names))
        extra = sorted(set(rmse_obj) - set(_PARTS))
        if extra:
            raise FuzzyConfigError(f"fit.rmse: unknown key {extra[0]!r} (expected train, held_out)")
        counts = {key: _count(obj.get(key), f"fit.{key}") for key in _COUNTS}
        demo_s = _real(obj.get("demo_s"), "fit.demo_s")
        holdout = _real(obj.get("holdout"), "fit.holdout")
        seed = obj.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise FuzzyConfigError(f"fit.seed: expected a whole number, got {seed!r}")
        demos = _strings(obj.get("demos", []), "fit.demos")
        return cls(
            method, names, rmse, demo_s=demo_s, holdout=holdout, seed=seed, demos=demos, **counts
        )


def read_network_document(data: Mapping[str, object]) -> tuple[TSNetwork, FitReport | None]:
    """A network file's parsed JSON -> (the network, its fit report or ``None``)."""
    net = network_from_dict(data)
    fit = data.get("fit")
    return net, None if fit is None else FitReport.from_dict(fit, net.outputs)


def _mapping(value: object, path: str) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise FuzzyConfigError(f"{path}: expected an object, got {value!r}")
    return value


def _strings(value: object, path: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple):
        raise FuzzyConfigError(f"{path}: expected a list of strings, got {value!r}")
    for i, item in enumerate(value):
        if not isinstance(item, str):
            raise FuzzyConfigError(f"{path}[{i}]: expected a string, got {item!r}")
    return tuple(value)


def _errors(value: object, path: str, n: int) -> Rmse:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise FuzzyConfigError(
            f"{path}: expected a list of {n} numbers (one per output), got {value!r}"
        )
    out: list[float | None] = []
    for i, item in enumerate(value):
        if item is None:
            out.append(None)
            continue
        number = _real(item, f"{path}[{i}]")
        assert number is not None
        if number < 0.0:
            raise FuzzyConfigError(f"{path}[{i}]: an RMSE is >= 0, got {item!r}")
        out.append(number)
    return tuple(out)


def _real(value: object, path: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise FuzzyConfigError(f"{path}: expected a finite number or null, got {value!r}")
    return float(value)


def _count(value: object, path: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise FuzzyConfigError(f"{path}: expected a whole number >= 0, got {value!r}")
    return value
