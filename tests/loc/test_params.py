"""Localiser parameters as JSON: built-in sets, round trip, and clear refusals."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from core.loc.errors import ConfigurationError
from core.loc.localiser import LocaliserParams
from core.loc.params import (
    load_localiser_params,
    localiser_params_from_dict,
    localiser_params_to_dict,
)


def test_default_file_is_the_dataclass_default() -> None:
    assert load_localiser_params("default") == LocaliserParams()


def test_thesis_file_holds_the_thesis_values() -> None:
    p = load_localiser_params("thesis")
    assert p.orientation.rate_input == "body"
    assert p.orientation.yaw.q_scaling == "per_step"
    assert p.orientation.yaw.q_angle == pytest.approx(0.01 * (math.pi / 180) ** 2)
    assert p.orientation.yaw.p0_angle_rad2 == 0.0
    assert p.position.q_diag == (1e-3, 1e-3, 1e-4, 1e-4, 1e-9, 1e-9)
    assert p.position.r_encoder_diag == (1e-4, 1e-4) and p.position.r_rssi_db2 == 40.0


def test_round_trip_through_json(tmp_path: Path) -> None:
    params = load_localiser_params("thesis")
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(localiser_params_to_dict(params)))
    assert load_localiser_params(path) == params


def test_partial_files_take_defaults() -> None:
    p = localiser_params_from_dict({"filter": "ukf", "position": {"r_rssi_db2": 9}})
    assert p.filter == "ukf" and p.position.r_rssi_db2 == 9.0
    assert p.orientation == LocaliserParams().orientation


def test_bad_files_are_refused_with_the_field_named() -> None:
    with pytest.raises(ConfigurationError, match=r"position: unknown field\(s\) r_rsi"):
        localiser_params_from_dict({"position": {"r_rsi": 9.0}})
    with pytest.raises(ConfigurationError, match=r"filter: 'pf' is not one of 'ekf', 'ukf'"):
        localiser_params_from_dict({"filter": "pf"})
    with pytest.raises(ConfigurationError, match=r"position.q_diag\[2\]: expected a number"):
        localiser_params_from_dict({"position": {"q_diag": [1, 1, "x", 1, 1, 1]}})
    with pytest.raises(ConfigurationError, match="one entry per state"):
        localiser_params_from_dict({"position": {"q_diag": [1, 1]}})
    with pytest.raises(ConfigurationError, match="default, thesis"):
        load_localiser_params("fast")
