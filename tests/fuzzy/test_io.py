"""JSON files: exact round trips and configuration errors that point at the bad field."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from core.fuzzy import (
    FuzzyConfigError,
    TSNetwork,
    load_network,
    network_from_dict,
    network_to_dict,
    save_network,
)
from tests.fuzzy.strategies import grid_net, networks

EXAMPLE: dict[str, Any] = {
    "format": "nfnav-ts",
    "version": 2,
    "name": "goal_seeking",
    "comment": "sigmoid shoulders at +-20 deg, a gaussian at 0",
    "inputs": [
        {
            "name": "heading_error_deg",
            "terms": [
                {"label": "NE", "kind": "sigmoid", "params": [-20, -5]},
                {"label": "CE", "kind": "gaussian", "params": [0, 10]},
                {"label": "PO", "kind": "sigmoid", "params": [20, 5]},
            ],
        },
        {
            "name": "north_force",
            "terms": [
                {"label": "PEN", "kind": "triangular", "params": [0, 0, 2]},
                {"label": "REN", "kind": "triangular", "params": [0, 2, 4]},
                {"label": "GRN", "kind": "triangular", "params": [2, 4, 4]},
            ],
        },
    ],
    "outputs": ["steering_deg", "speed"],
    "rules": [
        {
            "label": "R1",
            "if": {"heading_error_deg": "PO"},
            "then": {"steering_deg": -30, "speed": 1},
        },
        {
            "label": "R2",
            "if": {"heading_error_deg": "NE", "north_force": None},
            "then": {"steering_deg": 30, "speed": 1},
        },
        {
            "label": "R3",
            "if": {"heading_error_deg": "CE", "north_force": "PEN"},
            "then": {"steering_deg": {"bias": 0.0, "heading_error_deg": -1.0}, "speed": 0.8},
        },
        {"if": {"north_force": "GRN"}, "then": {"steering_deg": 0, "speed": 0.2}},
    ],
}


def test_example_loads_with_the_documented_meaning() -> None:
    net = load_network(EXAMPLE)
    assert (net.name, net.version, net.comment) == ("goal_seeking", 2, EXAMPLE["comment"])
    assert net.outputs == ("steering_deg", "speed")
    assert [r.label for r in net.rules] == ["R1", "R2", "R3", ""]
    assert net.rules[0].antecedent == (2, None)
    assert net.rules[1].antecedent == (0, None)  # null means "not used"
    assert net.rules[3].antecedent == (None, 2)
    # One linear output makes the rule linear; its constant output becomes a bias.
    assert net.rules[2].linear == ((0.0, -1.0, 0.0), (0.8, 0.0, 0.0))
    assert net.rules[0].consequent == (-30.0, 1.0) and net.rules[0].linear is None
    steering, speed = net.evaluate_one([40.0, 0.0])
    assert steering == pytest.approx(-30.0, abs=0.1) and speed == pytest.approx(1.0, abs=1e-3)


def test_save_then_load_is_exact(tmp_path: Path) -> None:
    net = load_network(EXAMPLE)
    path = tmp_path / "net.json"
    save_network(net, path)
    again = load_network(path)
    assert again == net
    assert network_to_dict(again) == network_to_dict(net)
    assert json.loads(path.read_text()) == network_to_dict(net)
    assert [p.name for p in tmp_path.iterdir()] == ["net.json"]  # no temporary left behind


def test_awkward_floats_survive_the_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(31)
    net = grid_net(2, 3, 2, rng, linear=True)
    premise = net.premise_vector() + 0.1 + 0.2  # binary fractions with long expansions
    consequent = net.consequent_vector() * (1.0 / 3.0) + 1e-17
    tuned = net.with_parameters(premise, consequent)
    save_network(tuned, tmp_path / "tuned.json")
    loaded = load_network(str(tmp_path / "tuned.json"))
    assert loaded.premise_vector().tolist() == premise.tolist()
    assert loaded.consequent_vector().tolist() == consequent.tolist()
    assert loaded == tuned


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(net=networks())
def test_dict_round_trip_of_random_networks(net: TSNetwork) -> None:
    data = network_to_dict(net)
    assert network_from_dict(json.loads(json.dumps(data))) == net


def _mutated(path: str, value: Any) -> dict[str, Any]:
    """EXAMPLE with one field replaced (``value`` is ``DELETE`` to remove it)."""
    data = copy.deepcopy(EXAMPLE)
    *parents, last = _parse(path)
    target: Any = data
    for key in parents:
        target = target[key]
    if value is DELETE:
        del target[last]
    else:
        target[last] = value
    return data


def _parse(path: str) -> list[str | int]:
    keys: list[str | int] = []
    for part in path.split("."):
        name, *indices = part.replace("]", "").split("[")
        if name:
            keys.append(name)
        keys.extend(int(i) for i in indices)
    return keys


DELETE = object()

CASES = [
    (
        "rules[2].if.north_force",
        "XX",
        "rules[2].if: unknown term 'XX' for input 'north_force' (terms: PEN, REN, GRN)",
    ),
    (
        "rules[1].if.south_force",
        "PEN",
        "rules[1].if: unknown input 'south_force' (inputs: heading_error_deg, north_force)",
    ),
    ("rules[0].then.speed", DELETE, "rules[0].then: missing output 'speed'"),
    ("rules[0].then.turn", 1.0, "rules[0].then: unknown output 'turn'"),
    ("rules[0].then.speed", "fast", "rules[0].then.speed: expected a number, got 'fast'"),
    (
        "rules[2].then.steering_deg.gain",
        1.0,
        "rules[2].then.steering_deg: unknown coefficient 'gain'",
    ),
    (
        "rules[2].then.steering_deg.bias",
        float("nan"),
        "rules[2].then.steering_deg.bias: expected a finite number, got nan",
    ),
    ("rules[3].if", ["GRN"], "rules[3].if: expected an object, got ['GRN']"),
    ("rules[3].when", {}, "rules[3]: unknown key 'when' (expected one of: label, if, then)"),
    (
        "inputs[0].terms[1].params",
        [0, -10],
        "inputs[0].terms[1].params: gaussian width a must be > 0, got a=-10.0",
    ),
    (
        "inputs[1].terms[1].params",
        [0, 5, 4],
        "inputs[1].terms[1].params: triangular c must be <= r, got c=5.0 > r=4.0",
    ),
    ("inputs[0].terms[0].params", [1, 2, 3], "inputs[0].terms[0].params: sigmoid takes 2"),
    (
        "inputs[0].terms[0].params[1]",
        True,
        "inputs[0].terms[0].params[1]: expected a number, got True",
    ),
    (
        "inputs[0].terms[2].kind",
        "bell",
        "inputs[0].terms[2].kind: unknown membership kind 'bell' (expected one of gaussian",
    ),
    (
        "inputs[0].terms[2].label",
        "NE",
        "inputs[0].terms[2].label: duplicate term label 'NE' for input 'heading_error_deg'",
    ),
    (
        "inputs[1].name",
        "heading_error_deg",
        "inputs[1].name: duplicate input name 'heading_error_deg'",
    ),
    ("inputs[1].name", "bias", "inputs[1].name: 'bias' is reserved"),
    ("inputs[0].terms", [], "inputs[0].terms: expected a non-empty list"),
    ("outputs[1]", "steering_deg", "outputs[1]: duplicate output name 'steering_deg'"),
    ("rules", [], "rules: expected a non-empty list"),
    ("format", "fis", "format: expected 'nfnav-ts', got 'fis'"),
    ("version", "1", "version: expected an integer, got '1'"),
    ("name", DELETE, "missing required key 'name'"),
    ("rule", [], "unknown key 'rule' (expected one of: format, version, name"),
]


@pytest.mark.parametrize(("path", "value", "message"), CASES, ids=[c[0] for c in CASES])
def test_config_errors_name_the_field_value_and_expectation(
    path: str, value: Any, message: str
) -> None:
    with pytest.raises(FuzzyConfigError) as info:
        network_from_dict(_mutated(path, value))
    assert message in str(info.value)
    assert isinstance(info.value, ValueError)


def test_file_errors_name_the_file(tmp_path: Path) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "nfnav-ts",\n "name": }')
    with pytest.raises(FuzzyConfigError, match=r"broken\.json: not valid JSON: .* line 2 column"):
        load_network(broken)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(_mutated("rules[2].if.north_force", "XX")))
    with pytest.raises(FuzzyConfigError, match=r"wrong\.json: rules\[2\]\.if: unknown term 'XX'"):
        load_network(wrong)
    listed = tmp_path / "list.json"
    listed.write_text("[]")
    with pytest.raises(FuzzyConfigError, match="expected a JSON object, got list"):
        load_network(listed)
