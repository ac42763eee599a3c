"""Record a real simulated run, read every channel back: the values are what was written."""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from core.record import channels as ch
from core.record import grid_cells, point_fields, read_recording, yaw_of
from core.record.reader import Recording
from tests.record.conftest import TELEOP, RecordedRun, run_u_trap

EVERY_CYCLE = (
    ch.POSE_TRUE,
    ch.POSE_ESTIMATE,
    ch.POSE_ODOMETRY,
    ch.TF,
    ch.SONAR,
    ch.LASER,
    ch.CMD,
    ch.NAV_CMD,
    ch.NAV_STATE,
    ch.EXPLAIN,
    ch.LOC_COVARIANCE,
)


@pytest.fixture(scope="module")
def rec(recorded_run: RecordedRun) -> Recording:
    return read_recording(recorded_run.path)


def test_the_file_is_complete_and_has_every_channel(
    rec: Recording, recorded_run: RecordedRun
) -> None:
    assert not rec.truncated and rec.stopped_at == ""
    assert rec.chunks >= 2  # 64 KiB chunks: the run spans several
    n = len(recorded_run.written.frames)
    assert n == 40  # 4 s at 10 Hz
    for topic in EVERY_CYCLE:
        assert len(rec.get(topic)) == n, topic
    for topic in (ch.GRID, ch.PLAN, ch.MAP, ch.IMU, ch.RSSI, ch.EVENTS, ch.LOG):
        assert rec.get(topic), topic
    assert set(rec.channels) <= {spec.topic for spec in ch.CHANNELS}
    for spec in ch.CHANNELS:
        if spec.topic in rec.channels:
            info = rec.channels[spec.topic]
            assert info.schema_name == spec.schema_name
            assert info.message_encoding == "json"


def test_the_mcap_package_indexed_reader_sees_the_same_messages(
    rec: Recording, recorded_run: RecordedRun
) -> None:
    from mcap.reader import make_reader

    with recorded_run.path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts: Counter[str] = Counter()
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            json.loads(message.data)
    assert counts == Counter({t: len(m) for t, m in rec.messages.items()})
    assert summary.statistics.message_count == rec.message_count


def test_poses_commands_and_scans_equal_what_was_written(
    rec: Recording, recorded_run: RecordedRun
) -> None:
    frames = recorded_run.written.frames
    for i, frame in enumerate(frames):
        for topic, pose in (
            (ch.POSE_TRUE, frame.true_pose),
            (ch.POSE_ESTIMATE, frame.estimate.pose if frame.estimate else None),
            (ch.POSE_ODOMETRY, frame.odometry),
        ):
            assert pose is not None
            t, m = rec.get(topic)[i]
            assert t == pytest.approx(frame.time_s, abs=1e-9)
            p = m["pose"]["position"]
            assert (p["x"], p["y"]) == (pose.x_m, pose.y_m)
            heading = math.remainder(pose.heading_rad, 2 * math.pi)
            assert yaw_of(m["pose"]["orientation"]) == pytest.approx(heading, abs=1e-12)
        for topic, cmd in ((ch.CMD, frame.command), (ch.NAV_CMD, frame.nav_command)):
            m = rec.get(topic)[i][1]
            got = (m["speed_mps"], m["turn_rate_radps"], m["steering_rad"])
            assert got == (cmd.speed_mps, cmd.turn_rate_radps, cmd.steering_rad)
        sonar = point_fields(rec.get(ch.SONAR)[i][1])
        assert np.array_equal(sonar["range"], frame.sonar_ranges_m)
        assert np.array_equal(sonar["fresh"].astype(bool), frame.sonar_fresh)
        assert len(sonar["range"]) == 16
        laser = rec.get(ch.LASER)[i][1]
        assert frame.laser is not None
        assert laser["ranges"] == frame.laser.ranges_m.tolist()
        assert laser["start_angle"] == frame.laser.angles_rad[0]
        assert laser["end_angle"] == frame.laser.angles_rad[-1]
        state = rec.get(ch.NAV_STATE)[i][1]
        assert state["goal_reached"] == frame.goal_reached
        assert state["step_time_s"] == pytest.approx(frame.step_time_us * 1e-6)
        assert frame.estimate is not None
        cov = rec.get(ch.LOC_COVARIANCE)[i][1]
        assert cov["position_var_x_m2"] == frame.estimate.position_cov_m2[0][0]
        assert cov["yaw_var_rad2"] == frame.estimate.yaw_var_rad2


def test_sonar_points_sit_at_the_echoes_of_the_mounts(rec: Recording) -> None:
    from core.robots import load_robot

    robot = load_robot("p3at")
    pts = point_fields(rec.get(ch.SONAR)[0][1])
    for i, mount in enumerate(robot.sonars):
        r = pts["range"][i]
        assert pts["x"][i] == pytest.approx(mount.x_m + r * math.cos(mount.heading_rad), abs=1e-5)
        assert pts["y"][i] == pytest.approx(mount.y_m + r * math.sin(mount.heading_rad), abs=1e-5)
        assert pts["echo"][i] == (r < robot.sonar_max_range_m)


def test_grid_key_frames_equal_the_grid_at_their_time(
    rec: Recording, recorded_run: RecordedRun
) -> None:
    grids = {round(t, 6): (q, origin, cell) for t, q, origin, cell in recorded_run.written.grids}
    messages = rec.get(ch.GRID)
    assert len(messages) >= 4  # t = 0, 1, 2, 3 s (once per second) and the final state
    times = [t for t, _ in messages]
    # Key frames at least a second apart; the last (the state at closing) may come sooner.
    assert all(b - a >= 1.0 - 1e-9 for a, b in itertools.pairwise(times[:-1]))
    for t, m in messages:
        q, origin, cell = grids[round(t, 6)]
        cells, (x_m, y_m), cell_m = grid_cells(m)
        assert cell_m == cell
        row0 = round((y_m - origin[1]) / cell)
        col0 = round((x_m - origin[0]) / cell)
        rebuilt = np.zeros_like(q)
        rebuilt[row0 : row0 + cells.shape[0], col0 : col0 + cells.shape[1]] = cells
        assert np.array_equal(rebuilt, q)
    assert grid_cells(messages[-1][1])[0].sum() > 0


def test_plan_events_imu_rssi_and_attachments(rec: Recording, recorded_run: RecordedRun) -> None:
    plan = rec.get(ch.PLAN)[0][1]
    points = plan["entities"][0]["lines"][0]["points"]
    assert len(points) >= 2
    events = [(t, m["kind"], m["detail"], m["who"]) for t, m in rec.get(ch.EVENTS)]
    kind, detail, who = TELEOP
    assert (pytest.approx(recorded_run.written.teleop_time_s), kind, detail, who) in events
    assert events[-1][1:] == ("stop", "time limit", "episode")
    assert [m["message"] for _, m in rec.get(ch.LOG)] == [
        f"{k}: {d}" if d else k for _, k, d, _ in events
    ]
    imu_written = [s for f in recorded_run.written.frames for s in f.imu]
    imu_read = rec.get(ch.IMU)
    assert len(imu_read) == len(imu_written) > 0
    for sample, (t, m) in zip(imu_written, imu_read, strict=True):
        assert t == pytest.approx(sample.time_s, abs=1e-9)
        assert m["gyro_z_radps"] == sample.gyro_radps[2]
        assert m["accel_x_mps2"] == sample.accel_mps2[0]
        assert m["mag_y_t"] == pytest.approx(sample.mag_ut[1] * 1e-6, rel=1e-15)
    rssi_written = [r for f in recorded_run.written.frames for r in f.rssi]
    rssi_read = rec.get(ch.RSSI)
    assert len(rssi_read) == len(rssi_written) > 0
    assert [(x["name"], x["rssi_dbm"]) for x in rssi_read[0][1]["readings"]] == list(
        rssi_written[0].dbm
    )
    assert rec.meta["map"] == "u_trap" and rec.meta["test"] is True
    assert rec.meta["format_version"] == 1
    assert json.loads(rec.attachments["map.json"])["name"] == "u_trap"
    assert json.loads(rec.attachments["robot.json"])["name"] == "p3at"


def test_explain_is_recorded_in_si(rec: Recording) -> None:
    m = rec.get(ch.EXPLAIN)[5][1]
    assert m["controller"] == "bbfh"
    assert "heading_error_rad" in m and "heading_error_deg" not in m
    assert "turn_rad" in m["behaviour"] and "points_m" not in m["plan"]
    assert set(m["forces"]) >= {"north", "west", "east"}


def test_times_are_monotonic_per_channel(rec: Recording) -> None:
    for topic, messages in rec.messages.items():
        times = [t for t, _ in messages]
        assert times == sorted(times), topic


def test_recording_changes_no_result(recorded_run: RecordedRun) -> None:
    plain, _ = run_u_trap(None)
    a, b = plain.to_json(), recorded_run.result.to_json()
    a.pop("step_time_us")
    b.pop("step_time_us")
    assert a == b


def test_bad_files_say_what_to_do(tmp_path: Path) -> None:
    from core.record import RecordingError

    with pytest.raises(RecordingError, match=r"no such file.*--record"):
        read_recording(tmp_path / "missing.mcap")
    text = tmp_path / "notes.mcap"
    text.write_text("hello")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        read_recording(text)
    with pytest.raises(RecordingError, match="folder"):
        read_recording(tmp_path)


def test_every_message_matches_its_channel_schema(recorded_run: RecordedRun) -> None:
    jsonschema_rs = pytest.importorskip("jsonschema_rs")
    from mcap.reader import make_reader

    with recorded_run.path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        validators = {
            c.topic: jsonschema_rs.validator_for(json.loads(summary.schemas[c.schema_id].data))
            for c in summary.channels.values()
        }
        checked = Counter()
        for _, channel, message in reader.iter_messages():
            errors = list(validators[channel.topic].iter_errors(json.loads(message.data)))
            assert not errors, f"{channel.topic}: {errors[0]}"
            checked[channel.topic] += 1
    assert len(checked) == len(validators)
    # The schemas are strict enough to catch a wrong message.
    bad = {"timestamp": {"sec": 0, "nsec": 0}, "speed_mps": "fast"}
    assert list(validators[ch.CMD].iter_errors(bad))
