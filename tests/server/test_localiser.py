"""With --localiser on, the state carries the estimate, its covariance and attitude."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from server.settings import SettingsError, load_settings
from tests.server.conftest import AUTH, make_client


def test_estimate_fields_follow_the_localiser(tmp_path: Path) -> None:
    with make_client(tmp_path, localiser="on") as client:
        for _ in range(20):
            assert client.post("/api/run/step", headers=AUTH).status_code == 200
        st = client.get("/api/state").json()
        est, true = st["pose_est"], st["pose_true"]
        assert (
            est is not None and math.hypot(est["x_m"] - true["x_m"], est["y_m"] - true["y_m"]) < 1.0
        )
        cov = st["covariance"]
        assert len(cov) == 2 and cov[0][0] > 0 and cov[1][1] > 0 and cov[0][1] == cov[1][0]
        att = st["attitude_est"]
        assert abs(att["roll_rad"]) < 0.2 and abs(att["pitch_rad"]) < 0.2
        assert abs(math.remainder(att["yaw_rad"] - true["heading_rad"], math.tau)) < 0.5


def test_without_localiser_estimates_are_null(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        client.post("/api/run/step", headers=AUTH)
        st = client.get("/api/state").json()
        assert st["pose_est"] is None and st["attitude_est"] is None and st["covariance"] is None


def test_localiser_flag_is_checked() -> None:
    with pytest.raises(SettingsError, match="on or off"):
        load_settings({"localiser": "maybe"}, {})
