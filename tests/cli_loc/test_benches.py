"""``nfnav loc-bench`` and ``nfnav orient-bench``: JSON contracts and numbers on known data."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.io
from scipy.spatial.transform import Rotation

from cli.main import main
from core.bench.loc_bench import path_crlb_m
from core.datasets import data_dir
from core.loc.rssi import crlb_static_position
from core.loc.synthetic import thesis_access_points

BROAD = data_dir("broad")
AXIS_KEYS = {"rmse_m", "mae_m", "thesis_metric", "thesis_reported"}
ORIENT_KEYS = {"trial", "filter", "total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"}


def _raw(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main(list(argv)) == 0
    out: dict[str, Any] = json.loads(capsys.readouterr().out)
    return out


def test_loc_bench_json_has_exactly_the_agreed_keys(capsys: pytest.CaptureFixture[str]) -> None:
    fixed = _json(capsys, "loc-bench", "--scenario", "thesis-circle", "--seeds", "1", "--json")
    assert set(fixed) == {
        "scenario",
        "filter",
        "x",
        "y",
        "rmse_2d_m",
        "settle_time_s",
        "crlb_m",
    }
    assert fixed["scenario"] == "thesis-circle" and fixed["filter"] == "ekf"
    for axis in ("x", "y"):
        values = fixed[axis]
        assert isinstance(values, dict) and set(values) == AXIS_KEYS
        # The thesis's metric is sqrt(mean|e|) = sqrt(MAE).
        assert values["thesis_metric"] == pytest.approx(math.sqrt(values["mae_m"]), abs=2e-4)
    assert fixed["x"]["thesis_reported"] == 0.4491
    literal = _json(
        capsys, "loc-bench", "--scenario", "thesis-circle", "--seeds", "1", "--json",
        "--thesis-literal",
    )  # fmt: skip
    # Seed 0, measured: fixed 0.43 m, literal 0.82 m; the bound 0.21 m (1001 readings per AP).
    assert isinstance(fixed["rmse_2d_m"], float) and isinstance(literal["rmse_2d_m"], float)
    assert fixed["rmse_2d_m"] < 0.5 < literal["rmse_2d_m"]
    assert fixed["crlb_m"] == literal["crlb_m"] and 0.15 < fixed["crlb_m"] < fixed["rmse_2d_m"]


def test_loc_bench_ukf_and_static_init(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(
        capsys, "loc-bench", "--scenario", "static-init", "--filter", "ukf", "--seeds", "1",
        "--json",
    )  # fmt: skip
    assert out["filter"] == "ukf"
    assert isinstance(out["rmse_2d_m"], float) and out["rmse_2d_m"] < 0.4
    assert out["settle_time_s"] == 0.0  # the least-squares start is already under 1 m


def test_loc_bench_refuses_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["loc-bench", "--scenario", "square"]) == 2
    assert "thesis-circle" in capsys.readouterr().err
    assert main(["loc-bench", "--scenario", "static", "--filter", "pf"]) == 2


def test_path_bound_standing_still_is_the_static_fix_bound() -> None:
    aps = thesis_access_points()
    xy = np.tile([5.0, 5.0], (100, 1))
    assert path_crlb_m(aps, xy) == pytest.approx(crlb_static_position(aps, None, (5.0, 5.0), 100))


def _synthetic_trial(path: Path, rng: np.random.Generator, gyro_bias: float = 0.01) -> None:
    """A BROAD-format trial: slow tilts under 15° and a turn, ideal sensors plus noise."""
    rate = 285.7
    t = np.arange(0.0, 30.0, 1.0 / rate)
    euler_zyx = np.column_stack(
        [0.8 * np.sin(0.2 * t), np.radians(10) * np.sin(0.5 * t), np.radians(8) * np.sin(0.3 * t)]
    )
    R = Rotation.from_euler("ZYX", euler_zyx)  # ENU <- FLU
    g, field, dip = 9.81, 40.0, math.radians(50.0)
    accel = R.inv().apply([0.0, 0.0, g]) + 0.05 * rng.standard_normal((t.size, 3))
    mag = R.inv().apply([0.0, field * math.cos(dip), -field * math.sin(dip)])
    mag += 0.3 * rng.standard_normal((t.size, 3))
    rel = (R[:-1].inv() * R[1:]).as_rotvec() * rate
    gyro = np.vstack([rel, rel[-1]]) + gyro_bias + 0.01 * rng.standard_normal((t.size, 3))
    quat = R.as_quat()[:, [3, 0, 1, 2]]
    scipy.io.savemat(
        str(path),
        {
            "imu_acc": accel,
            "imu_gyr": gyro,
            "imu_mag": mag,
            "opt_quat": quat,
            "movement": np.ones((t.size, 1)),
            "sampling_rate": np.array([[rate]]),
        },
    )


def test_orient_bench_on_synthetic_data(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("ahrs", reason="the Madgwick reference needs the bench extra (ahrs)")
    trial = tmp_path / "synthetic.mat"
    _synthetic_trial(trial, np.random.default_rng(4))
    kf = _json(capsys, "orient-bench", "--data", str(trial), "--json")
    assert set(kf) == ORIENT_KEYS | {"reference", "references", "references_unavailable"}
    ref = kf["reference"]
    assert isinstance(ref, dict) and set(ref) == ORIENT_KEYS
    assert kf["trial"] == "synthetic" and kf["filter"] == "kf"
    # Exact kinematics and white noise: both filters stay within a couple of degrees.
    assert isinstance(kf["total_rmse_deg"], float) and kf["total_rmse_deg"] < 2.0
    assert isinstance(ref["total_rmse_deg"], float) and ref["total_rmse_deg"] < 3.0
    assert kf["heading_rmse_deg"] <= kf["total_rmse_deg"]
    gyro = _json(capsys, "orient-bench", "--data", str(trial), "--json", "--filter", "gyro")
    assert gyro["total_rmse_deg"] > 5 * kf["total_rmse_deg"]


def test_orient_bench_on_a_broad_excerpt(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("ahrs", reason="the Madgwick reference needs the bench extra (ahrs)")
    source = BROAD / "10_undisturbed_slow_translation_A.mat"
    raw = scipy.io.loadmat(str(source))
    n = int(90 * float(np.asarray(raw["sampling_rate"]).reshape(-1)[0]))  # the first 90 s
    keys = ("imu_acc", "imu_gyr", "imu_mag", "opt_quat", "movement")
    excerpt = tmp_path / "trial10_excerpt.mat"
    scipy.io.savemat(
        str(excerpt),
        {k: np.asarray(raw[k])[:n] for k in keys} | {"sampling_rate": raw["sampling_rate"]},
    )
    out = _json(capsys, "orient-bench", "--data", str(excerpt), "--json")
    ref = out["reference"]
    assert isinstance(ref, dict)
    # Measured on this excerpt: kf 1.89° total, Madgwick 3.31°.
    assert out["total_rmse_deg"] < 2.5
    assert out["total_rmse_deg"] <= ref["total_rmse_deg"]


def _broad_excerpts(folder: Path, seconds: float) -> list[str]:
    """The first ``seconds`` of each shipped BROAD trial, saved under ``folder``."""
    folder.mkdir()
    names = []
    for source in sorted(BROAD.glob("*.mat")):
        raw = scipy.io.loadmat(str(source))
        n = int(seconds * float(np.asarray(raw["sampling_rate"]).reshape(-1)[0]))
        keys = ("imu_acc", "imu_gyr", "imu_mag", "opt_quat", "movement")
        scipy.io.savemat(
            str(folder / source.name),
            {k: np.asarray(raw[k])[:n] for k in keys} | {"sampling_rate": raw["sampling_rate"]},
        )
        names.append(source.stem)
    return names


def test_orient_bench_references_on_every_shipped_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for package in ("ahrs", "vqf", "imufusion"):
        pytest.importorskip(package, reason="the references need the bench extra")
    folder = tmp_path / "broad"
    names = _broad_excerpts(folder, 55.0)  # scoring starts after 33-40 s
    assert len(names) == 3
    outs = json.loads(_raw(capsys, "orient-bench", "--data", str(folder), "--json"))
    assert isinstance(outs, list) and [o["trial"] for o in outs] == names
    for out in outs:
        refs = out["references"]
        assert list(refs) == ["madgwick", "vqf", "fusion"] and out["references_unavailable"] == {}
        for ref in refs.values():
            assert set(ref) == ORIENT_KEYS - {"trial", "filter"}
            assert all(math.isfinite(v) and v >= 0.0 for v in ref.values())
        # Madgwick in `references` is the run behind `reference`, number for number.
        assert refs["madgwick"] == {k: out["reference"][k] for k in refs["madgwick"]}
    # One file gives one object, the same as in the folder's list.
    first = str(folder / f"{names[0]}.mat")
    assert _json(capsys, "orient-bench", "--data", first, "--json") == outs[0]
    # Several files print the table: a row per trial, ours and each reference's three RMSEs.
    two = [str(folder / f"{n}.mat") for n in names[1:]]
    table = _raw(capsys, "orient-bench", "--data", *two).splitlines()
    assert all(g in table[1] for g in ("ours (kf)", "madgwick", "vqf", "fusion"))
    assert table[2].split()[1:] == ["total", "head", "incl"] * 4
    for line, out in zip(table[3:], outs[1:], strict=True):
        cells = line.split()
        assert cells[0] == out["trial"] and len(cells) == 13
        assert float(cells[1]) == pytest.approx(out["total_rmse_deg"], abs=1e-3)
        fusion = out["references"]["fusion"]["total_rmse_deg"]
        assert float(cells[10]) == pytest.approx(fusion, abs=1e-3)


def test_orient_bench_refuses_bad_paths(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["orient-bench", "--data", str(tmp_path / "missing")]) == 2
    assert "no such file or folder" in capsys.readouterr().err
    assert main(["orient-bench", "--data", str(tmp_path)]) == 2  # an empty folder
    assert "holds no .mat trial" in capsys.readouterr().err
    junk = tmp_path / "junk.mat"
    scipy.io.savemat(str(junk), {"x": np.zeros(3)})
    assert main(["orient-bench", "--data", str(junk)]) == 2
    assert "not a BROAD trial" in capsys.readouterr().err


def test_orient_bench_static_test_and_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, "orient-bench", "--static-test", "--json")
    assert {"r_0.01", "r_0.6", "adaptive", "compass_yaw_std_deg"} <= set(out)
    stds = {k: out[k]["yaw_std_after_settle_deg"] for k in ("r_0.01", "r_0.6", "adaptive")}
    # A larger R smooths more; every filter is steadier than the raw compass.
    assert stds["r_0.6"] < stds["r_0.01"] < out["compass_yaw_std_deg"]
    assert main(["orient-bench"]) == 2
    assert "--data" in capsys.readouterr().err
    assert main(["orient-bench", "--data", "/nonexistent.mat"]) == 2
    assert main(["orient-bench", "--data", "x.mat", "--filter", "ekf"]) == 2
