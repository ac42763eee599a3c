"""The carrot point: look-ahead along the path from the robot's projection."""

import math

import pytest

from core.plan.follower import PathFollower


def test_carrot_is_lookahead_along_the_path_from_the_projection() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    f.set_path([(0.0, 0.0), (10.0, 0.0)])
    c = f.carrot((2.0, 0.3))
    assert c.point_m == pytest.approx((3.0, 0.0))
    assert c.off_path_m == pytest.approx(0.3)
    assert c.remaining_m == pytest.approx(8.0)
    assert not c.at_end


def test_carrot_shortens_before_a_sharp_turn() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    f.set_path([(0.0, 0.0), (2.0, 0.0), (2.0, 0.2), (2.0, 5.0)])
    c = f.carrot((1.5, 0.0))
    assert c.lookahead_m == pytest.approx(0.6)
    straight = f.carrot((0.0, 0.0))
    assert straight.lookahead_m == pytest.approx(1.0)


def test_near_the_end_the_carrot_is_the_goal() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    f.set_path([(0.0, 0.0), (3.0, 0.0)])
    c = f.carrot((2.5, 0.0))
    assert c.at_end and c.point_m == (3.0, 0.0)


def test_the_carrot_never_sits_within_a_navigator_goal_tolerance_of_the_robot() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    # A hairpin: the point 1 m along the path lies right beside the robot.
    f.set_path([(0.0, 0.0), (0.5, 0.0), (0.5, 0.1), (0.0, 0.1), (0.0, 3.0)])
    c = f.carrot((0.1, 0.05))
    assert math.dist(c.point_m, (0.1, 0.05)) >= 0.6 - 1e-9 or c.at_end


def test_progress_does_not_jump_back_to_an_earlier_pass_of_the_path() -> None:
    f = PathFollower(0.5, 0.3, 45.0)
    # Out along y = 0 and back along y = 0.2.
    f.set_path([(0.0, 0.0), (5.0, 0.0), (5.0, 0.2), (0.0, 0.2)])
    f.carrot((4.9, 0.1))
    back = f.carrot((3.0, 0.2))
    assert back.remaining_m == pytest.approx(3.0, abs=0.05)


def test_points_ahead_sample_the_next_stretch_of_path() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    f.set_path([(0.0, 0.0), (10.0, 0.0)])
    pts = f.points_ahead((1.0, 0.2), 0.3, 2.0, 0.5)
    assert pts[:, 0] == pytest.approx([1.3, 1.8, 2.3, 2.8])
    assert pts[:, 1] == pytest.approx([0.0] * 4)
    assert f.points_ahead((9.9, 0.0), 0.3, 2.0, 0.5).shape == (0, 2)


def test_no_path_is_an_error_not_a_carrot() -> None:
    f = PathFollower(1.0, 0.6, 45.0)
    with pytest.raises(ValueError, match="no path"):
        f.carrot((0.0, 0.0))
