"""A recording as a replay timeline: each cycle's state holds what was recorded for it.

The recording is the package's real simulated run (``conftest.run_u_trap``: the P3-AT in
``u_trap`` with sonar, laser and the localiser), whose frames were kept as they were
written; every state of the timeline is checked against them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from cli.args import resolve_map
from core.maps import map_to_dict
from core.record import RecordingError
from core.record import channels as ch
from core.record.encode import si_explain
from core.record.reader import Recording
from core.record.replay import (
    Timeline,
    live_explain,
    load_timeline,
    recorded_map,
    robot_from_json,
)
from core.robots import load_robot
from core.types import wrap_angle
from tests.record.conftest import TELEOP, RecordedRun


@pytest.fixture(scope="module")
def timeline(recorded_run: RecordedRun) -> Timeline:
    return load_timeline(recorded_run.path)


def assert_close(actual: object, expected: object, where: str = "") -> None:
    """Nested data equal, numbers to 1e-9 (units converted back and forth)."""
    if isinstance(expected, Mapping):
        assert isinstance(actual, Mapping), where
        assert set(actual) == set(expected), f"{where}: {set(actual) ^ set(expected)}"
        for k, v in expected.items():
            assert_close(actual[k], v, f"{where}.{k}")
    elif isinstance(expected, list | tuple):
        assert isinstance(actual, list | tuple) and len(actual) == len(expected), where
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_close(a, e, f"{where}[{i}]")
    elif isinstance(expected, bool) or expected is None or isinstance(expected, str):
        assert actual == expected, where
    elif isinstance(expected, int | float):
        if math.isnan(expected):
            assert actual is None or math.isnan(float(actual)), where  # type: ignore[arg-type]
        else:
            assert actual == pytest.approx(expected, rel=1e-9, abs=1e-9), where
    else:
        raise AssertionError(f"{where}: unexpected {type(expected).__name__}")


def _pose(state: Mapping[str, Any], key: str) -> tuple[float, float, float]:
    p = state[key]
    return p["x_m"], p["y_m"], p["heading_rad"]


def test_one_state_per_recorded_cycle_with_the_console_layout(
    timeline: Timeline, recorded_run: RecordedRun
) -> None:
    frames = recorded_run.written.frames
    assert timeline.cycles == len(frames) == 40
    assert timeline.times_s == pytest.approx([f.time_s for f in frames], abs=1e-9)
    assert timeline.period_s == pytest.approx(0.1)
    from server.wire import StateOut

    state = timeline.state(5)
    # The same top-level keys as the live console's state, in a valid layout.
    assert set(state) == set(StateOut.model_fields)
    StateOut.model_validate(state)
    assert state["replay"] is None and state["map_version"] == 1
    assert state["backend"] == "sim" and state["mode"] == "auto"


def test_poses_sonar_laser_and_commands_are_the_recorded_ones(
    timeline: Timeline, recorded_run: RecordedRun
) -> None:
    robot = load_robot("p3at")
    for i, f in enumerate(recorded_run.written.frames):
        s = timeline.state(i)
        assert s["time_s"] == pytest.approx(f.time_s, abs=1e-9)
        truth = (f.true_pose.x_m, f.true_pose.y_m, f.true_pose.heading_rad)
        assert _pose(s, "pose_true") == pytest.approx(truth, abs=1e-9)
        assert f.estimate is not None and f.odometry is not None
        est = f.estimate.pose
        assert _pose(s, "pose_est") == pytest.approx((est.x_m, est.y_m, est.heading_rad), abs=1e-9)
        odo = f.odometry
        assert _pose(s, "pose_odom") == pytest.approx((odo.x_m, odo.y_m, odo.heading_rad), abs=1e-9)
        assert_close(s["covariance"], [list(r) for r in f.estimate.position_cov_m2], "cov")
        assert s["attitude_est"]["yaw_rad"] == pytest.approx(f.estimate.yaw_rad)
        assert s["attitude_true"]["yaw_rad"] == pytest.approx(truth[2], abs=1e-9)
        sonar = s["sonar"]
        assert sonar["ranges_m"] == f.sonar_ranges_m.tolist()  # float64, exact
        x, y, h = truth
        for (ox, oy), a, m in zip(
            sonar["origins_xy_m"], sonar["headings_rad"], robot.sonars, strict=True
        ):
            assert math.hypot(ox - x, oy - y) == pytest.approx(math.hypot(m.x_m, m.y_m))
            assert a == pytest.approx(wrap_angle(h + m.heading_rad), abs=1e-9)
        assert f.laser is not None and s["laser"] is not None
        laser = s["laser"]
        assert laser["ranges_m"] == f.laser.ranges_m.tolist()
        expected = [wrap_angle(h + a) for a in f.laser.angles_rad.tolist()]
        assert laser["angles_rad"] == pytest.approx(expected, abs=1e-9)
        assert laser["max_range_m"] == f.laser.max_range_m
        cmd = s["command"]
        assert (cmd["speed_mps"], cmd["turn_rate_radps"], cmd["steering_rad"]) == (
            f.command.speed_mps,
            f.command.turn_rate_radps,
            f.command.steering_rad,
        )
        assert s["controller"] == f.controller == "bbfh"
        assert s["stop_reason"] == f.stop_reason
        assert s["goal_reached"] is f.goal_reached
        assert s["collisions"] == (f.collisions or 0)
        assert s["loop"]["step_time_us"] == pytest.approx(f.step_time_us, rel=1e-9)
        assert len(s["footprint_xy_m"]) == 4


def test_explain_and_plan_come_back_in_the_live_units(
    timeline: Timeline, recorded_run: RecordedRun
) -> None:
    for i, f in enumerate(recorded_run.written.frames):
        s = timeline.state(i)
        assert f.explain is not None
        live = dict(f.explain)
        plan = live.pop("plan")
        assert_close(s["explain"], live, f"explain {i}")
        assert isinstance(plan, dict)
        assert f.plan_points_m is not None
        points = plan.pop("points_m")
        assert_close(s["plan"], plan, "plan")
        assert_close(s["plan_path_m"], [list(p) for p in f.plan_points_m], "plan_path_m")
        assert_close(points, s["plan_path_m"], "the live plan's points")
        assert s["planner"] == "map"
    # The inverse of the recorder's conversion, on a whole explain().
    explain = recorded_run.written.frames[-1].explain
    assert explain is not None and isinstance(explain["plan"], dict)
    without_points = {k: v for k, v in explain["plan"].items() if k != "points_m"}
    assert_close(live_explain(si_explain(explain)), {**explain, "plan": without_points})


def test_the_grid_is_the_latest_key_frame(timeline: Timeline, recorded_run: RecordedRun) -> None:
    written = {
        round(t, 6): (cells, origin, cell_m)
        for t, cells, origin, cell_m in recorded_run.written.grids
    }
    keyframes = timeline.recording.get(ch.GRID)
    assert len(keyframes) >= 2
    seen = set()
    for i, t in enumerate(timeline.times_s):
        grid = timeline.grid(i)
        assert grid is not None and grid.index >= 0  # the first cycle writes a key frame
        key_time = keyframes[grid.index][0]
        assert key_time <= t
        cells, origin, cell_m = written[round(key_time, 6)]
        # The crop, put back where it came from, is the whole grid at the key frame's time.
        col0 = round((grid.origin_xy_m[0] - origin[0]) / cell_m)
        row0 = round((grid.origin_xy_m[1] - origin[1]) / cell_m)
        whole = np.zeros_like(cells)
        rows, cols = grid.cells.shape
        whole[row0 : row0 + rows, col0 : col0 + cols] = grid.cells
        assert np.array_equal(whole, cells), t
        assert grid.cell_m == cell_m and grid.limit >= 4.0
        seen.add(grid.index)
    assert seen == set(range(len(keyframes)))  # every key frame is shown somewhere


def test_events_are_the_timeline_markers(timeline: Timeline, recorded_run: RecordedRun) -> None:
    markers = timeline.markers()
    recorded = timeline.recording.get(ch.EVENTS)
    assert [(m.time_s, m.kind) for m in markers] == [(t, e["kind"]) for t, e in recorded]
    teleop = [m for m in markers if m.kind == TELEOP[0]]
    assert len(teleop) == 1
    assert teleop[0].time_s == pytest.approx(recorded_run.written.teleop_time_s)
    assert teleop[0].text == f"{TELEOP[1]} ({TELEOP[2]})"
    assert {"replan"} <= {m.kind for m in markers}


def test_the_map_and_robot_are_the_recorded_ones(timeline: Timeline) -> None:
    world = resolve_map("u_trap", None, None)
    assert timeline.map_from == "map.json"
    assert map_to_dict(timeline.map) == map_to_dict(world)
    assert timeline.robot == load_robot("p3at")
    raw = timeline.recording.attachments["robot.json"]
    assert robot_from_json(json.loads(raw)) == load_robot("p3at")


def _without(
    rec: Recording, *, attachments: tuple[str, ...] = (), topics: tuple[str, ...] = ()
) -> Recording:
    return dataclasses.replace(
        rec,
        attachments={k: v for k, v in rec.attachments.items() if k not in attachments},
        messages={k: v for k, v in rec.messages.items() if k not in topics},
    )


def test_without_map_json_the_map_comes_from_the_lines_or_the_trajectory(
    timeline: Timeline,
) -> None:
    rec = _without(timeline.recording, attachments=("map.json",))
    start = {"name": "A", "x_m": -6.0, "y_m": 0.5, "heading_rad": 0.0}
    meta = {**rec.metadata["nfnav"], "start": json.dumps(start), "goal": '{"x_m": 6, "y_m": 0}'}
    rec.metadata = {**rec.metadata, "nfnav": meta}
    world = resolve_map("u_trap", None, None)
    from_lines, where = recorded_map(rec)
    assert where == "/map lines"
    b = world.bounds
    assert (from_lines.bounds.xmin_m, from_lines.bounds.ymax_m) == pytest.approx(
        (b.xmin_m, b.ymax_m)
    )
    assert len(from_lines.obstacles) == len(world.obstacles)
    # The start and goal come from the metadata.
    assert [(p.name, p.x_m, p.y_m) for p in from_lines.starts] == [("A", -6.0, 0.5)]
    assert [(g.name, g.x_m, g.y_m) for g in from_lines.goals] == [("goal", 6.0, 0.0)]
    bare, where = recorded_map(_without(rec, topics=(ch.MAP,)))
    assert where == "trajectory bounds" and not bare.obstacles
    for _, x, y, _h in timeline.trajectory():
        assert bare.bounds.contains(x, y)
    # A timeline of such a file still plays.
    assert Timeline(_without(rec, topics=(ch.MAP,))).state(3)["pose_true"] is not None


def test_a_file_without_nav_state_is_refused_with_how_to_record(timeline: Timeline) -> None:
    with pytest.raises(RecordingError, match=r"no /nav/state.*nfnav run --record FILE\.mcap"):
        Timeline(_without(timeline.recording, topics=(ch.NAV_STATE,)))


def test_index_and_speed_estimates(timeline: Timeline) -> None:
    t = timeline.times_s
    assert timeline.index_at(t[0] - 5.0) == 0
    assert timeline.index_at(t[7]) == 7
    assert timeline.index_at(t[7] + 0.05) == 7  # the cycle at or before
    assert timeline.index_at(t[-1] + 9.0) == timeline.cycles - 1
    assert timeline.speed_estimate(0) == (0.0, 0.0)
    a, b = timeline.pose_true(19), timeline.pose_true(20)
    assert a is not None and b is not None
    speed, turn = timeline.speed_estimate(20)
    dt = t[20] - t[19]
    assert speed * dt == pytest.approx(
        (b[0] - a[0]) * math.cos(b[2]) + (b[1] - a[1]) * math.sin(b[2])
    )
    assert turn * dt == pytest.approx(wrap_angle(b[2] - a[2]))
    assert timeline.state(20)["speed_mps"] == pytest.approx(speed)
