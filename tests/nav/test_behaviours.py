import itertools
import math

import pytest

from core.nav.behaviours import Behaviours
from core.nav.params import load_bbfh_params
from core.nav.sectors import SectorForces


@pytest.fixture(scope="module")
def b() -> Behaviours:
    return Behaviours(load_bbfh_params().behaviour_files)


def forces(**kw: float) -> SectorForces:
    base = dict(
        north=0.0,
        west=0.0,
        east=0.0,
        north_west=0.0,
        north_east=0.0,
        west_north=0.0,
        east_north=0.0,
    )
    base.update(kw)
    return SectorForces(**base)


def test_steering_sign_and_limit(b):
    # Heading change to the left (counter-clockwise) needs positive steering, and never
    # more than the mechanical limit.
    assert b.steer(40.0, 30.0) > 25.0
    assert b.steer(-40.0, 30.0) < -25.0
    assert b.steer(0.0, 30.0) == pytest.approx(0.0, abs=1e-9)
    assert abs(b.steer(170.0, 30.0)) <= 30.0
    # Monotone between the limits.
    vals = [b.steer(t, 30.0) for t in range(-60, 61, 5)]
    assert all(v2 >= v1 - 1e-9 for v1, v2 in itertools.pairwise(vals))


def test_obstacle_avoidance_turns_away_from_loaded_side(b):
    left_blocked = b.avoid(forces(north=6.0, north_west=5.0, west_north=2.0), 0.5)
    right_blocked = b.avoid(forces(north=6.0, north_east=5.0, east_north=2.0), 0.5)
    assert left_blocked is not None and right_blocked is not None
    assert left_blocked.turn_deg < -20.0  # turn right, clockwise
    assert right_blocked.turn_deg > 20.0
    assert left_blocked.speed_factor < 0.5  # slow near a large North force
    assert b.avoid(forces(north=6.0, north_west=2.0, north_east=2.2), 0.5) is None


def test_obstacle_avoidance_speed_falls_with_north_force(b):
    speeds = [b.avoid_toward(forces(north=f), 1.0).speed_factor for f in (0.0, 2.5, 6.0)]
    assert speeds[0] > 0.95 and speeds[1] == pytest.approx(0.5, abs=0.05) and speeds[2] < 0.3


def test_wall_following_holds_the_wall(b):
    far = b.follow_wall(forces(west=0.0), left=True)
    near = b.follow_wall(forces(west=21.0), left=True)
    right_far = b.follow_wall(forces(east=0.0), left=False)
    blocked = b.follow_wall(forces(west=6.0, north=7.5), left=True)
    assert far.turn_deg > 15.0  # no wall: turn toward the left side
    assert near.turn_deg < -15.0  # too close: turn away
    assert right_far.turn_deg < -15.0
    assert blocked.turn_deg < -30.0  # wall ahead: turn away hard
    assert far.speed_factor == 1.0


def test_reverse_goal_seeking_drives_backwards_when_goal_behind(b):
    _steer_ahead, dir_ahead = b.goal_seek_fr(5.0)
    steer_behind, dir_behind = b.goal_seek_fr(175.0)
    assert dir_ahead > 0.5 and dir_behind < -0.5
    assert abs(steer_behind) < 5.0
    assert math.copysign(1.0, b.goal_seek_fr(60.0)[0]) == -1.0
