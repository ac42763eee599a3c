"""JSON files for Takagi-Sugeno networks (format ``"nfnav-ts"``).

Layout::

    {"format": "nfnav-ts", "version": 1, "name": "goal_seeking",
     "comment": "where the numbers come from",
     "inputs": [{"name": "heading_error_deg",
                 "terms": [{"label": "NE", "kind": "sigmoid", "params": [-20, -5]}, ...]}],
     "outputs": ["steering_deg"],
     "rules": [{"label": "R1", "if": {"heading_error_deg": "PO"}, "then": {"steering_deg": -30}},
               {"label": "R2", "if": {"heading_error_deg": "CE"},
                "then": {"steering_deg": {"bias": 0.0, "heading_error_deg": -1.0}}}]}

``version`` is the network's own revision (bump it when the numbers change); ``comment`` is
optional, and so is ``fit``: an object saying how a learned network was fitted (``nfnav
train`` writes it; :mod:`core.learn.fit_report` reads it), which inference ignores.
Membership ``params`` follow :data:`core.fuzzy.membership.PARAMETER_NAMES`. A rule's
``if`` names the term used for each input it tests (inputs left out, or ``null``, are not
used). ``then`` gives every output either a constant or a linear function ``{"bias": b,
<input>: c, ...}`` (omitted coefficients are 0); a rule with any linear output is stored as a
linear rule, its constant outputs becoming biases with zero coefficients.

Every problem raises :class:`FuzzyConfigError` naming the JSON path of the field, the bad value
and what was expected, e.g. ``rules[3].if: unknown term 'XX' for input 'north_force' (terms:
PEN, REN, GRN)``. Saving then loading gives back an equal network (floats are written with
``repr`` precision, so the round trip is exact).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from core.atomic import write_atomic
from core.fuzzy.errors import FuzzyConfigError
from core.fuzzy.membership import PARAMETER_NAMES, MembershipFunction
from core.fuzzy.network import InputVariable, Rule, TSNetwork

__all__ = ["FORMAT", "load_network", "network_from_dict", "network_to_dict", "save_network"]

FORMAT = "nfnav-ts"
_TOP_KEYS = ("format", "version", "name", "comment", "inputs", "outputs", "rules", "fit")
_BIAS = "bias"


def load_network(source: str | os.PathLike[str] | Mapping[str, object]) -> TSNetwork:
    """Load a network from a JSON file path or from an already parsed mapping."""
    if isinstance(source, Mapping):
        return network_from_dict(source)
    path = Path(source)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise FuzzyConfigError(
            f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from exc
    if not isinstance(data, Mapping):
        raise FuzzyConfigError(f"{path}: expected a JSON object, got {type(data).__name__}")
    try:
        return network_from_dict(data)
    except FuzzyConfigError as exc:
        raise FuzzyConfigError(f"{path}: {exc}") from exc


def save_network(
    net: TSNetwork, path: str | os.PathLike[str], fit: Mapping[str, object] | None = None
) -> None:
    """Write ``net`` as JSON, with ``fit`` (how it was fitted) when given; the file is
    replaced atomically (a reader never sees half)."""
    data = network_to_dict(net)
    if fit is not None:
        data["fit"] = dict(fit)
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    write_atomic(path, text)


def network_to_dict(net: TSNetwork) -> dict[str, object]:
    """The JSON-ready description of ``net`` (see the module docstring)."""
    names = [v.name for v in net.inputs]
    rules: list[dict[str, object]] = []
    for rule in net.rules:
        condition = {
            var.name: var.terms[term][0]
            for var, term in zip(net.inputs, rule.antecedent, strict=True)
            if term is not None
        }
        then: dict[str, object] = {}
        for o, output in enumerate(net.outputs):
            if rule.linear is not None:
                row = rule.linear[o]
                then[output] = {_BIAS: row[0], **dict(zip(names, row[1:], strict=True))}
            else:
                then[output] = rule.consequent[o]
        entry: dict[str, object] = {"label": rule.label} if rule.label else {}
        entry.update({"if": condition, "then": then})
        rules.append(entry)
    return {
        "format": FORMAT,
        "version": net.version,
        "name": net.name,
        "comment": net.comment,
        "inputs": [
            {
                "name": var.name,
                "terms": [
                    {"label": label, "kind": mf.kind, "params": list(mf.params)}
                    for label, mf in var.terms
                ],
            }
            for var in net.inputs
        ],
        "outputs": list(net.outputs),
        "rules": rules,
    }


def network_from_dict(data: Mapping[str, object]) -> TSNetwork:
    """Build a network from its JSON description, validating every field."""
    required = ("format", "name", "inputs", "outputs", "rules")
    _check_keys(data, "", required=required, allowed=_TOP_KEYS)
    if data["format"] != FORMAT:
        raise FuzzyConfigError(f"format: expected {FORMAT!r}, got {data['format']!r}")
    name = _string(data["name"], "name")
    if "fit" in data:
        _mapping(data["fit"], "fit")  # its fields are core.learn.fit_report's to check
    comment = _string(data.get("comment", ""), "comment")
    version = data.get("version", 1)
    if isinstance(version, bool) or not isinstance(version, int):
        raise FuzzyConfigError(f"version: expected an integer, got {version!r}")
    inputs = _inputs(data["inputs"])
    outputs = _outputs(data["outputs"])
    rules = [
        _rule(item, f"rules[{i}]", inputs, outputs)
        for i, item in enumerate(_list(data["rules"], "rules", non_empty=True))
    ]
    return TSNetwork(name, inputs, outputs, rules, comment, version)


def _inputs(raw: object) -> list[InputVariable]:
    inputs: list[InputVariable] = []
    for k, item in enumerate(_list(raw, "inputs", non_empty=True)):
        path = f"inputs[{k}]"
        obj = _mapping(item, path)
        _check_keys(obj, path, required=("name", "terms"), allowed=("name", "terms"))
        name = _string(obj["name"], f"{path}.name", non_empty=True)
        if name == _BIAS:
            raise FuzzyConfigError(
                f"{path}.name: {_BIAS!r} is reserved (it names the constant of a linear "
                "consequent); choose another input name"
            )
        if any(v.name == name for v in inputs):
            raise FuzzyConfigError(f"{path}.name: duplicate input name {name!r}")
        terms: list[tuple[str, MembershipFunction]] = []
        for j, term in enumerate(_list(obj["terms"], f"{path}.terms", non_empty=True)):
            tpath = f"{path}.terms[{j}]"
            tobj = _mapping(term, tpath)
            keys = ("label", "kind", "params")
            _check_keys(tobj, tpath, required=keys, allowed=keys)
            label = _string(tobj["label"], f"{tpath}.label", non_empty=True)
            if any(existing == label for existing, _ in terms):
                raise FuzzyConfigError(
                    f"{tpath}.label: duplicate term label {label!r} for input {name!r}"
                )
            kind = tobj["kind"]
            if kind not in PARAMETER_NAMES:
                raise FuzzyConfigError(
                    f"{tpath}.kind: unknown membership kind {kind!r} "
                    f"(expected one of {', '.join(PARAMETER_NAMES)})"
                )
            params = [
                _number(p, f"{tpath}.params[{i}]")
                for i, p in enumerate(_list(tobj["params"], f"{tpath}.params"))
            ]
            try:
                terms.append((label, MembershipFunction(kind, tuple(params))))  # type: ignore[arg-type]
            except FuzzyConfigError as exc:
                raise FuzzyConfigError(f"{tpath}.{exc}") from exc
        inputs.append(InputVariable(name, tuple(terms)))
    return inputs


def _outputs(raw: object) -> list[str]:
    outputs: list[str] = []
    for o, item in enumerate(_list(raw, "outputs", non_empty=True)):
        name = _string(item, f"outputs[{o}]", non_empty=True)
        if name in outputs:
            raise FuzzyConfigError(f"outputs[{o}]: duplicate output name {name!r}")
        outputs.append(name)
    return outputs


def _rule(raw: object, path: str, inputs: Sequence[InputVariable], outputs: list[str]) -> Rule:
    obj = _mapping(raw, path)
    _check_keys(obj, path, required=("if", "then"), allowed=("label", "if", "then"))
    label = _string(obj.get("label", ""), f"{path}.label")
    condition = _mapping(obj["if"], f"{path}.if")
    names = [v.name for v in inputs]
    for key in condition:
        if key not in names:
            raise FuzzyConfigError(f"{path}.if: unknown input {key!r} (inputs: {', '.join(names)})")
    antecedent: list[int | None] = []
    for var in inputs:
        term = condition.get(var.name)
        if term is None:
            antecedent.append(None)
            continue
        if not isinstance(term, str) or term not in var.labels:
            raise FuzzyConfigError(
                f"{path}.if: unknown term {term!r} for input {var.name!r} "
                f"(terms: {', '.join(var.labels)})"
            )
        antecedent.append(var.labels.index(term))
    then = _mapping(obj["then"], f"{path}.then")
    for key in then:
        if key not in outputs:
            raise FuzzyConfigError(
                f"{path}.then: unknown output {key!r} (outputs: {', '.join(outputs)})"
            )
    rows: list[tuple[float, ...]] = []
    linear = False
    for output in outputs:
        opath = f"{path}.then.{output}"
        if output not in then:
            raise FuzzyConfigError(
                f"{path}.then: missing output {output!r} (every rule gives every output: "
                f"{', '.join(outputs)})"
            )
        value = then[output]
        if isinstance(value, Mapping):
            linear = True
            rows.append(_linear(value, opath, names))
        else:
            rows.append((_number(value, opath),) + (0.0,) * len(names))
    if linear:
        return Rule(tuple(antecedent), (), tuple(rows), label)
    return Rule(tuple(antecedent), tuple(row[0] for row in rows), None, label)


def _linear(value: Mapping[str, object], path: str, names: list[str]) -> tuple[float, ...]:
    for key in value:
        if key != _BIAS and key not in names:
            raise FuzzyConfigError(
                f"{path}: unknown coefficient {key!r} (expected {_BIAS!r} or an input: "
                f"{', '.join(names)})"
            )
    bias = _number(value.get(_BIAS, 0.0), f"{path}.{_BIAS}")
    return (bias, *(_number(value.get(n, 0.0), f"{path}.{n}") for n in names))


def _check_keys(
    obj: Mapping[str, object], path: str, required: Sequence[str], allowed: Sequence[str]
) -> None:
    where = f"{path}: " if path else ""
    for key in obj:
        if key not in allowed:
            raise FuzzyConfigError(
                f"{where}unknown key {key!r} (expected one of: {', '.join(allowed)})"
            )
    for key in required:
        if key not in obj:
            raise FuzzyConfigError(f"{where}missing required key {key!r}")


def _mapping(value: object, path: str) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise FuzzyConfigError(f"{path}: expected an object, got {value!r}")
    return value


def _list(value: object, path: str, non_empty: bool = False) -> list[object]:
    if not isinstance(value, list | tuple):
        raise FuzzyConfigError(f"{path}: expected a list, got {value!r}")
    if non_empty and not value:
        raise FuzzyConfigError(f"{path}: expected a non-empty list")
    return list(value)


def _string(value: object, path: str, non_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise FuzzyConfigError(f"{path}: expected a string, got {value!r}")
    if non_empty and not value:
        raise FuzzyConfigError(f"{path}: expected a non-empty string")
    return value


def _number(value: object, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FuzzyConfigError(f"{path}: expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise FuzzyConfigError(f"{path}: expected a finite number, got {value!r}")
    return number
