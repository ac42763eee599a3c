from core.nav.escape import EscapeMonitor
from core.nav.params import EscapeParams
from core.nav.sectors import ZERO_FORCES, SectorForces


def boxed() -> SectorForces:
    return SectorForces(9.0, 9.0, 9.0, 4.0, 4.0, 4.0, 4.0)


def test_boxed_in_triggers_a_reverse_of_ten_steps_then_returns_to_idle():
    m = EscapeMonitor(EscapeParams(reverse_steps=10, cooldown_s=1.0))
    m.update(0.0, 0.0, 0.0, 10.0, boxed(), True)
    assert m.reversing and m.status().trigger == "boxed_in"
    for k in range(10):
        assert m.reversing, k
        m.update(0.1 * (k + 1), 0.0, 0.0, 10.0, boxed(), True)
    assert m.state == "idle"
    # Cooldown: still boxed in, but no new escape within cooldown_s.
    m.update(1.2, 0.0, 0.0, 10.0, boxed(), True)
    assert m.state == "idle" and m.count == 1
    m.update(2.5, 0.0, 0.0, 10.0, boxed(), True)
    assert m.count == 2


def test_stall_triggers_only_while_commanding_motion():
    p = EscapeParams(stall_steps=5, stall_distance_m=0.05, progress_window_s=1e9)
    m = EscapeMonitor(p)
    for k in range(10):
        m.update(0.1 * k, 1.0, 1.0, 10.0, ZERO_FORCES, False)
    assert m.state == "idle"
    for k in range(10, 16):
        m.update(0.1 * k, 1.0, 1.0, 10.0, ZERO_FORCES, True)
    assert m.status().trigger == "stalled"


def test_no_progress_leads_to_wall_following_until_closer_than_the_trap():
    p = EscapeParams(progress_window_s=5.0, progress_min_m=0.5, reverse_steps=2)
    m = EscapeMonitor(p)
    left_wall = SectorForces(0.0, 8.0, 0.0, 0.0, 0.0, 4.0, 0.0)
    t = 0.0
    # The robot moves (no stall) but gets no closer to the goal.
    while m.state == "idle":
        m.update(t, t, 0.0, 6.0, left_wall, True)
        t += 0.1
        assert t < 6.0
    assert m.status().trigger == "no_progress" and m.wall_side == "left"
    m.update(t, 0.0, 0.0, 6.0, left_wall, True)
    m.update(t + 0.1, 0.0, 0.0, 6.0, left_wall, True)
    assert m.state == "follow" and m.locked_wall_side == "left"
    m.update(t + 0.2, 0.0, 0.0, 5.9, left_wall, True)  # not yet 0.3 m closer
    assert m.state == "follow"
    m.update(t + 0.3, 0.0, 0.0, 5.5, left_wall, True)
    assert m.state == "idle" and m.locked_wall_side == ""


def test_follow_ends_when_the_wall_is_lost():
    p = EscapeParams(progress_window_s=2.0, reverse_steps=1, lost_wall_s=1.0)
    m = EscapeMonitor(p)
    wall = SectorForces(0.0, 0.0, 8.0, 0.0, 3.0, 0.0, 3.0)
    t = 0.0
    while m.state != "follow":
        m.update(t, t, 0.0, 6.0, wall, True)
        t += 0.1
        assert t < 5.0
    assert m.wall_side == "right"
    for _ in range(12):
        m.update(t, t, 0.0, 6.0, ZERO_FORCES, True)
        t += 0.1
    assert m.state == "idle"


def test_disabled_escape_never_triggers():
    m = EscapeMonitor(EscapeParams(enabled=False))
    for k in range(100):
        m.update(k * 1.0, 0.0, 0.0, 10.0, boxed(), True)
    assert m.count == 0 and m.state == "idle"
