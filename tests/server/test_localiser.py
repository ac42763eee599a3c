"""With --localiser on, the state carries the estimate, its covariance and attitude."""

from __future__ import annotations

import math
import time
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
        # Attitude is NED: yaw from north, clockwise (the simulated declination is 0).
        ned_yaw = math.pi / 2 - true["heading_rad"]
        assert abs(math.remainder(att["yaw_rad"] - ned_yaw, math.tau)) < 0.1


def test_odometry_alone_is_published_beside_the_estimate(tmp_path: Path) -> None:
    """pose_odom: the simulated encoders dead-reckoned without the other sensors (a robot
    with a wheel track: the car's encoders see no turn, so it has none)."""
    with make_client(tmp_path, localiser="on", speed="4", robot="p3at") as client:
        assert client.post("/api/run/start", headers=AUTH).status_code == 200
        deadline = time.monotonic() + 20.0
        st = client.get("/api/state").json()
        while st["time_s"] < 20.0 and st["run_state"] == "running":
            assert time.monotonic() < deadline
            time.sleep(0.05)
            st = client.get("/api/state").json()
        odom, true = st["pose_odom"], st["pose_true"]
        assert odom is not None
        gap_m = math.hypot(odom["x_m"] - true["x_m"], odom["y_m"] - true["y_m"])
        assert 0.0 < gap_m < 1.0  # close, and not the truth copied: encoders drift
        assert abs(math.remainder(odom["heading_rad"] - true["heading_rad"], math.tau)) < 0.3


def test_without_localiser_estimates_are_null(tmp_path: Path) -> None:
    with make_client(tmp_path) as client:
        client.post("/api/run/step", headers=AUTH)
        st = client.get("/api/state").json()
        assert st["pose_est"] is None and st["attitude_est"] is None and st["covariance"] is None
        assert st["pose_odom"] is None


def test_localiser_flag_is_checked() -> None:
    with pytest.raises(SettingsError, match="on or off"):
        load_settings({"localiser": "maybe"}, {})
