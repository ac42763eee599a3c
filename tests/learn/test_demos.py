"""Demonstration pairs from real recordings: only the operator's cycles, the right inputs,
the command in the network's units; time-block hold-out; clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.bench.episode import EpisodeConfig, run_episode
from core.fuzzy import load_network
from core.learn import (
    ActuatorModel,
    CommandInverse,
    DemoError,
    load_demos,
    time_block_split,
)
from core.maps import StartPose
from core.maps.loader import load_map
from core.nav.bbfh import BBFHNavigator
from core.nav.drive_command import steering_command
from core.nav.params import load_bbfh_params
from core.nav.registry import make_navigator
from core.record import EpisodeRecorder, Recorder, RecordParams, demo_segments, read_recording
from core.record import channels as ch
from core.robots import load_robot
from tests.learn.conftest import BEHAVIOUR, OPERATOR_S, Demo, record_partial_demo


def _operator_times(demo: Demo) -> list[float]:
    t = demo.truth
    return [
        time for time, op, cmd in zip(t.times, t.operator, t.commands, strict=True)
        if op and not cmd.is_stop
    ]  # fmt: skip


def test_the_loader_picks_only_the_operators_cycles(partial_demo: Demo) -> None:
    demos = load_demos([partial_demo.path], BEHAVIOUR)
    expected = _operator_times(partial_demo)
    assert 20 <= len(expected) <= 26  # 2.5 s at 10 Hz
    assert demos.time_s.tolist() == pytest.approx(expected)
    # The navigator drove the rest, and the loader says so.
    assert demos.skipped["navigator"] == len(partial_demo.truth.times) - len(expected)
    assert demos.input_names == ("side_force", "front_force")
    assert demos.output_names == ("turn_deg",)
    assert demos.duration_s == pytest.approx(0.1 * len(expected))


def test_pairs_hold_bbfhs_inputs_and_the_command_sent(partial_demo: Demo) -> None:
    demos = load_demos([partial_demo.path], BEHAVIOUR)
    truth = partial_demo.truth
    index = {t: i for i, t in enumerate(truth.times)}
    params = load_bbfh_params()
    goal_seeking = load_network(params.behaviour_files["goal_seeking"])
    for t, x, y in zip(demos.time_s, demos.x, demos.y, strict=True):
        i = index[min(index, key=lambda s: abs(s - t))]
        fed = truth.inputs[i][BEHAVIOUR]
        assert x.tolist() == pytest.approx([fed["side_force"], fed["front_force"]])
        # The target turn, through BBFH's low-level controller, gives the steering sent.
        (steering,) = goal_seeking.evaluate_one((-y[0],))
        sent = math.degrees(truth.commands[i].steering_rad or 0.0)
        if abs(sent) < params.max_steering_deg - 0.2:
            assert max(-30.0, min(30.0, steering)) == pytest.approx(sent, abs=1e-3)
        else:  # saturated: the target is a turn that saturates the controller as well
            assert abs(steering) >= params.max_steering_deg - 0.2
            assert math.copysign(1.0, steering) == math.copysign(1.0, sent)


def test_the_channel_round_trips_bbfhs_inputs_in_si(partial_demo: Demo) -> None:
    rec = read_recording(partial_demo.path)
    messages = rec.get(ch.BEHAVIOUR_INPUTS)
    assert len(messages) == len(partial_demo.truth.times)
    _, first = messages[0]
    fed = partial_demo.truth.inputs[0]
    assert first["controller"] == "bbfh"
    got = first["behaviours"]
    assert got[BEHAVIOUR] == pytest.approx(fed[BEHAVIOUR])
    assert got["obstacle_avoidance"]["north_force"] == pytest.approx(
        fed["obstacle_avoidance"]["north_force"]
    )
    assert got["goal_seeking"]["heading_error_rad"] == pytest.approx(
        math.radians(fed["goal_seeking"]["heading_error_deg"])
    )
    assert demo_segments(rec) == [(0.0, math.inf, BEHAVIOUR, "operator")]
    assert rec.get(ch.EVENTS)[0][1]["kind"] == "demo"


@pytest.mark.parametrize("robot_name", ["car", "p3at"])
def test_the_command_inverse_undoes_bbfhs_chain(robot_name: str) -> None:
    robot = load_robot(robot_name)
    params = load_bbfh_params()
    nav = BBFHNavigator(robot)
    actuator = ActuatorModel(
        robot.drive, robot.cruise_speed_mps, robot.wheelbase_m, params.skid_turn_gain,
        params.max_steering_deg,
    )  # fmt: skip
    inverse = CommandInverse(nav.behaviours.goal_seeking, actuator)
    for turn in (-25.0, -12.5, -3.0, 0.0, 0.7, 9.0, 21.0):
        steering = nav.behaviours.steer(turn, params.max_steering_deg)
        c = steering_command(robot, steering, 1.0, params.skid_turn_gain)
        (got,) = inverse.targets("wall_following_left", ("turn_deg",), c.speed_mps,
                                 c.turn_rate_radps, c.steering_rad)  # fmt: skip
        assert got == pytest.approx(turn, abs=0.02)
    big = steering_command(robot, 30.0, 0.5, params.skid_turn_gain)
    turn, speed = inverse.targets(
        "obstacle_avoidance", ("turn_deg", "speed"), -0.0 + big.speed_mps,
        big.turn_rate_radps, big.steering_rad,
    )  # fmt: skip
    assert 25.0 < turn < 45.0 and speed == pytest.approx(0.0)


def test_time_blocks_are_held_out_whole_with_a_guard(partial_demo: Demo) -> None:
    demos = load_demos([partial_demo.path], BEHAVIOUR)
    train, held = time_block_split(demos, 0.2, seed=3, block_s=10.0, guard_s=0.15)
    assert train.size and held.size
    assert not set(train) & set(held)
    t_train, t_held = demos.time_s[train], demos.time_s[held]
    # The held-out part is one contiguous stretch (a block), and no training pair lies
    # within the guard of it.
    assert np.all(np.diff(t_held) < 0.15)
    assert np.min(np.abs(t_train[:, None] - t_held[None, :])) > 0.15
    again = time_block_split(demos, 0.2, seed=3, block_s=10.0, guard_s=0.15)
    assert np.array_equal(again[0], train) and np.array_equal(again[1], held)
    everything, none = time_block_split(demos, 0.0)
    assert everything.size == len(demos) and none.size == 0


def test_an_end_mark_closes_the_demonstration(tmp_path: Path) -> None:
    with Recorder(tmp_path / "e.mcap", robot=load_robot("car")) as r:
        r.mark_demo(BEHAVIOUR, time_s=0.0)
        r.mark_demo("end", time_s=2.0)
        r.mark_demo("goal_seeking", time_s=3.0)
    assert demo_segments(read_recording(tmp_path / "e.mcap")) == [
        (0.0, 2.0, BEHAVIOUR, "operator"),
        (3.0, math.inf, "goal_seeking", "operator"),
    ]


def test_bad_demonstrations_say_what_to_change(partial_demo: Demo, tmp_path: Path) -> None:
    notes = tmp_path / "notes.mcap"
    notes.write_text("not a recording")
    with pytest.raises(DemoError, match="not an MCAP file"):
        load_demos([notes], BEHAVIOUR)
    with pytest.raises(DemoError, match="unknown behaviour 'dance'"):
        load_demos([partial_demo.path], "dance")
    with pytest.raises(DemoError, match="is a demo for wall_following_left"):
        load_demos([partial_demo.path], "wall_following_right")
    nobody = record_partial_demo(tmp_path / "nobody.mcap", window=(9.0, 9.0), duration_s=1.0)
    with pytest.raises(DemoError, match="the navigator drove every cycle"):
        load_demos([nobody.path], BEHAVIOUR)


def test_a_recording_without_behaviour_inputs_is_refused(tmp_path: Path) -> None:
    from core.bench.runner import default_maps_dir

    world = load_map(default_maps_dir() / "parallel_walls.json")
    robot = load_robot("car")
    path = tmp_path / "vfh.mcap"
    with Recorder(path, robot=robot, params=RecordParams(overwrite=True)) as rec:
        run_episode(
            world, robot, StartPose("S", -4.0, 0.0, 0.0), world.goals[0],
            make_navigator("vfh", robot), None, EpisodeConfig(max_time_s=0.5),
            observer=EpisodeRecorder(rec, explain=False),
        )  # fmt: skip
    with pytest.raises(DemoError, match="no /nav/behaviour_inputs channel"):
        load_demos([path], BEHAVIOUR)


def test_an_unmarked_recording_is_used_with_a_note(tmp_path: Path) -> None:
    demo = record_partial_demo(tmp_path / "u.mcap", mark=None)
    demos = load_demos([demo.path], BEHAVIOUR)
    assert demos.time_s.tolist() == pytest.approx(_operator_times(demo))
    assert any("not marked as a demonstration" in n for n in demos.notes)
    assert OPERATOR_S[0] <= float(demos.time_s.min())
