"""The orientation bench's references (Madgwick, VQF, Fusion): frame and quaternion conventions.

Each library is fed the FLU readings as given and returns w x y z quaternions, sensor to an
earth frame with z up (its own choice of north). On ideal sensors at a still tilted pose and
through a slow rotation, every reference must get the attitude right within a few degrees after
the bench's heading-offset removal: a wrong component order or a wrong unit would not.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.bench.orient_bench import (
    REFERENCES,
    BroadTrial,
    broad_errors_deg,
    orient_bench,
    reference_rotations,
)

pytest.importorskip("ahrs", reason="the references need the bench extra")
pytest.importorskip("vqf", reason="the references need the bench extra")
pytest.importorskip("imufusion", reason="the references need the bench extra")

RATE_HZ = 50.0


def _trial(euler_zyx_rad: np.ndarray, name: str) -> BroadTrial:
    """Ideal BROAD-format readings (FLU, specific force, µT) for ENU ← FLU Euler angles."""
    R = Rotation.from_euler("ZYX", euler_zyx_rad)
    g, field, dip = 9.81, 45.0, math.radians(60.0)
    accel = R.inv().apply([0.0, 0.0, g])
    mag = R.inv().apply([0.0, field * math.cos(dip), -field * math.sin(dip)])
    rel = (R[:-1].inv() * R[1:]).as_rotvec() * RATE_HZ
    gyro = np.vstack([rel, rel[-1]])
    n = len(euler_zyx_rad)
    scored = np.arange(n) >= int(10 * RATE_HZ)  # after every filter's start-up
    return BroadTrial(name, RATE_HZ, accel, gyro, mag, R.as_quat()[:, [3, 0, 1, 2]], scored)


def _still() -> BroadTrial:
    n = int(40 * RATE_HZ)
    pose = np.radians([120.0, -15.0, 25.0])  # yaw, pitch, roll
    return _trial(np.tile(pose, (n, 1)), "still")


def _slow_rotation() -> BroadTrial:
    t = np.arange(0.0, 60.0, 1.0 / RATE_HZ)
    euler = np.column_stack(
        [0.6 * t, np.radians(12) * np.sin(0.4 * t), np.radians(10) * np.sin(0.25 * t)]
    )
    return _trial(euler, "slow-rotation")


@pytest.mark.parametrize("name", REFERENCES)
def test_every_reference_holds_a_still_tilted_pose(name: str) -> None:
    trial = _still()
    err = broad_errors_deg(trial, reference_rotations(trial, name))
    assert err["inclination_rmse_deg"] < 1.0, err
    assert err["total_rmse_deg"] < 1.5, err


@pytest.mark.parametrize("name", REFERENCES)
def test_every_reference_follows_a_slow_rotation(name: str) -> None:
    trial = _slow_rotation()
    est = reference_rotations(trial, name)
    err = broad_errors_deg(trial, est)
    assert err["total_rmse_deg"] < 3.0, err
    # The same quaternions read in the wrong component order are far off: the test sees it.
    wrong = Rotation.from_quat(est.as_quat()[:, [3, 0, 1, 2]])
    assert broad_errors_deg(trial, wrong)["total_rmse_deg"] > 20.0


def test_bench_references_and_a_missing_package(monkeypatch: pytest.MonkeyPatch) -> None:
    trial = _slow_rotation()
    out = orient_bench(trial)
    refs = out["references"]
    assert isinstance(refs, dict) and list(refs) == list(REFERENCES)
    ref = out["reference"]
    assert isinstance(ref, dict)
    assert refs["madgwick"] == {k: ref[k] for k in refs["madgwick"]}
    assert out["references_unavailable"] == {}
    monkeypatch.setitem(sys.modules, "vqf", None)  # as if the package were not installed
    out = orient_bench(trial, references=("vqf", "fusion"))
    assert out["references"] == {"vqf": None, "fusion": refs["fusion"]}
    unavailable = out["references_unavailable"]
    assert isinstance(unavailable, dict) and "pip install" in unavailable["vqf"]
