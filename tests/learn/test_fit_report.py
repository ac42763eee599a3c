"""The ``fit`` object of a learned network file (core.learn.fit_report): written, read back
equal, ignored by the network loader, and every bad field named."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from core.fuzzy import FuzzyConfigError, load_network, network_to_dict, save_network
from core.learn import FitReport, read_network_document
from core.nav.params import load_bbfh_params

HAND = load_bbfh_params().behaviour_files

REPORT = FitReport(
    "hybrid",
    ("turn_deg", "speed"),
    {
        "train": {"before": (4.0, 0.3), "after": (2.0, 0.2)},
        "held_out": {"before": (4.5, None), "after": (2.5, None)},
    },
    pairs=120,
    train_pairs=90,
    held_out_pairs=0,
    demo_s=12.0,
    epochs=100,
    holdout=0.2,
    seed=-3,
    demos=("a.mcap", "b.mcap"),
)


def test_a_report_round_trips_through_the_network_file(tmp_path: Path) -> None:
    net = load_network(HAND["obstacle_avoidance"])
    path = tmp_path / "oa.json"
    save_network(net, path, fit=REPORT.to_dict())
    data = json.loads(path.read_text())
    assert data["fit"]["rmse"]["held_out"]["after"] == [2.5, None]
    assert load_network(path) == net  # the loader reads the network, the fit aside
    again, fit = read_network_document(data)
    assert again == net and fit == REPORT
    assert read_network_document(network_to_dict(net)) == (net, None)
    minimal = {"method": "lse", "outputs": ["turn_deg", "speed"], "rmse": data["fit"]["rmse"]}
    assert FitReport.from_dict(minimal).to_dict() == minimal


def _with(key: str, value: Any) -> dict[str, Any]:
    data = json.loads(json.dumps(REPORT.to_dict()))
    where = data
    *parents, leaf = key.split(".")
    for part in parents:
        where = where[part]
    where[leaf] = value
    return data


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("method", "", "fit.method: expected a non-empty string"),
        ("outputs", ["turn_deg"], "fit.rmse.train.before: expected a list of 1 numbers"),
        ("rmse.held_out.after", [1.0, "x"], "fit.rmse.held_out.after[1]: expected a finite"),
        ("rmse.train.before", [1.0, -2.0], "fit.rmse.train.before[1]: an RMSE is >= 0"),
        ("rmse.test", {}, "fit.rmse: unknown key 'test'"),
        ("pairs", 1.5, "fit.pairs: expected a whole number >= 0"),
        ("demo_s", float("inf"), "fit.demo_s: expected a finite number or null"),
        ("seed", "0", "fit.seed: expected a whole number"),
        ("demos", "a.mcap", "fit.demos: expected a list of strings"),
        ("loss", 1.0, "fit: unknown key 'loss'"),
    ],
)
def test_bad_fields_are_named(key: str, value: Any, message: str) -> None:
    with pytest.raises(FuzzyConfigError) as info:
        FitReport.from_dict(_with(key, value))
    assert message in str(info.value)


def test_the_report_must_speak_of_the_networks_outputs() -> None:
    net = load_network(HAND["goal_seeking"])
    data = {**network_to_dict(net), "fit": REPORT.to_dict()}
    with pytest.raises(FuzzyConfigError, match=r"fit.outputs: .* not the network's outputs"):
        read_network_document(data)
    with pytest.raises(FuzzyConfigError, match="fit: expected an object"):
        load_network({**network_to_dict(net), "fit": [1, 2]})
