"""``nfnav run --pose``: the default follows the map's access points; the JSON gains the errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main

AUTOLAB = str(Path(__file__).resolve().parents[2] / "maps" / "autolab16.json")


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict[str, object]]:
    code = main(["run", "--json", *args])
    return code, json.loads(capsys.readouterr().out)


def test_default_pose_is_the_estimate_on_a_map_with_access_points(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out = _run(capsys, "--map", AUTOLAB)
    assert code == 0 and out["success"] is True
    assert out["pose"] == "estimate"
    assert isinstance(out["pose_rmse_m"], float) and 0.0 < out["pose_rmse_m"] < 0.3


def test_truth_on_request_and_by_default_without_access_points(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out = _run(capsys, "--map", AUTOLAB, "--pose", "truth")
    assert code == 0 and out["pose"] == "truth" and out["pose_rmse_m"] == 0.0
    code, out = _run(capsys, "--map", "cluttered", "--max-time", "5")
    assert out["pose"] == "truth" and out["heading_rmse_deg"] == 0.0
    assert {"success", "collisions", "time_s", "steps", "noise"} <= set(out)
