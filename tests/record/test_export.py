"""Export: one CSV per channel with SI column names and a row per message; real plots."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.record import channels as ch
from core.record import read_recording
from core.record.export import csv_name, export_csv, export_plots, flatten_message
from core.record.reader import Recording
from tests.record.conftest import RecordedRun

#: Column names that carry no unit because their values have none (flags, counts, names,
#: dimensionless forces and firing strengths, levels).
UNITLESS = re.compile(
    r"^(frame_id|.*_parent|fresh_\d+|echo_\d+|beams|rows|columns|occupied_cells|max_count|"
    r"sum_count|entities|deleted|lines|point_count|level|name|message|kind|detail|who|"
    r"controller|mode|mode_value|locked_behaviour|in_control|overridden|goal_reached|"
    r"stop_reason|plan_status|plan_reason|collisions|is_stop|gated_rssi|initialising|"
    r"readings_\d+_name|forces_.*|arbiter_.*|behaviour_(speed_factor|reverse_drive|"
    r"trusting_plan)|escape_.*|planner_.*|plan_.*|grid_hits|state|.*_count|.*_status|"
    r"(behaviours|inputs)_.*_force)$"
)
UNIT = re.compile(r"_(m|s|rad|mps|radps|mps2|m2|rad2|t|dbm)$")


@pytest.fixture(scope="module")
def rec(recorded_run: RecordedRun) -> Recording:
    return read_recording(recorded_run.path)


@pytest.fixture(scope="module")
def csv_dir(rec: Recording, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("csv")
    files = export_csv(rec, out)
    assert sorted(p.name for p in files) == sorted(csv_name(t) for t in rec.messages)
    return out


def _read(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def test_one_csv_per_channel_with_a_row_per_message(rec: Recording, csv_dir: Path) -> None:
    for topic, messages in rec.messages.items():
        header, rows = _read(csv_dir / csv_name(topic))
        assert header[0] == "time_s", topic
        assert len(rows) == len(messages), topic
        assert [float(r["time_s"]) for r in rows] == [t for t, _ in messages], topic


def test_columns_carry_si_units(rec: Recording, csv_dir: Path) -> None:
    pose, _ = _read(csv_dir / "robot_pose_true.csv")
    assert {"x_m", "y_m", "heading_rad"} <= set(pose)
    cmd, _ = _read(csv_dir / "cmd.csv")
    assert {"speed_mps", "turn_rate_radps", "steering_rad"} <= set(cmd)
    sonar, rows = _read(csv_dir / "sonar.csv")
    assert [f"range_{i:02d}_m" for i in range(16)] == [c for c in sonar if c.startswith("range")]
    first = rec.get(ch.SONAR)[0]
    assert float(rows[0]["range_00_m"]) == pytest.approx(
        flatten_message("foxglove.PointCloud", first[1])["range_00_m"]
    )
    imu, _ = _read(csv_dir / "imu.csv")
    assert {"accel_x_mps2", "gyro_z_radps", "mag_y_t"} <= set(imu)
    laser, _ = _read(csv_dir / "laser.csv")
    assert "range_180_m" in laser and "start_angle_rad" in laser
    tf, _ = _read(csv_dir / "tf.csv")
    assert {"base_link_x_m", "base_link_estimate_heading_rad"} <= set(tf)
    for topic in rec.messages:
        header, _ = _read(csv_dir / csv_name(topic))
        for name in header:
            assert UNIT.search(name) or UNITLESS.match(name), f"{topic}: column {name!r}"


def test_plots_exist_and_are_not_blank(rec: Recording, tmp_path: Path) -> None:
    files = export_plots(rec, tmp_path)
    names = {p.name for p in files}
    assert {
        "trajectory.png",
        "speed.png",
        "turn_rate.png",
        "mode.png",
        "closest_echo.png",
        "step_time.png",
        "pose_error.png",
    } <= names
    for path in files:
        assert path.stat().st_size > 5_000, path.name
        pixels = np.asarray(Image.open(path).convert("L"), dtype=np.float64)
        assert pixels.std() > 5.0, path.name  # more than a blank canvas
        assert len(np.unique(pixels)) > 20, path.name
