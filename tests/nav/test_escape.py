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


def test_out_of_control_the_monitor_suspends_and_keeps_its_counts():
    """While teleop or the stop mode drive, standing still is no trap: the monitor
    suspends (ends a manoeuvre, forgets the history) and starts afresh afterwards."""
    p = EscapeParams(stall_steps=5, stall_distance_m=0.05, progress_window_s=3.0)
    m = EscapeMonitor(p)
    for k in range(6):
        m.update(0.1 * k, 1.0, 1.0, 10.0, ZERO_FORCES, True)
    assert m.reversing and m.count == 1
    m.update(0.7, 1.0, 1.0, 10.0, ZERO_FORCES, True, in_control=False)
    assert m.state == "idle" and m.count == 1  # the manoeuvre ended, the count stays
    # Standing still for longer than both the stall and the progress windows: no escape.
    for k in range(8, 60):
        m.update(0.1 * k, 1.0, 1.0, 10.0, ZERO_FORCES, True, in_control=False)
    assert m.state == "idle" and m.count == 1
    # Back in control, the history starts afresh: a stall needs stall_steps again.
    for k in range(60, 64):
        m.update(0.1 * k, 1.0, 1.0, 10.0, ZERO_FORCES, True)
    assert m.state == "idle"
    m.update(6.4, 1.0, 1.0, 10.0, ZERO_FORCES, True)
    assert m.reversing and m.count == 2


def test_the_loop_tells_the_navigator_when_it_was_overridden():
    """ControlLoop marks the observation after an overridden cycle, so BBFH does not take
    a robot held in stop for a trapped one."""
    from core.bench.runner import default_maps_dir
    from core.loop import ControlLoop
    from core.maps import load_map
    from core.nav.registry import make_navigator
    from core.robots import load_robot
    from core.sim import SimConfig, Simulator
    from core.types import Command, Pose2D

    world = load_map(default_maps_dir() / "cluttered.json")
    (start, goal), *_ = world.scenario_pairs()
    robot = load_robot("p3at")
    nav = make_navigator("bbfh", robot)
    nav.reset(world)
    sim = Simulator(world, robot, Pose2D(start.x_m, start.y_m, start.heading_rad), SimConfig())
    loop = ControlLoop(sim, nav, (goal.x_m, goal.y_m))
    seen = [loop.cycle(Command.stop()).observation.in_control for _ in range(300)]  # 30 s
    assert seen[0] and not any(seen[1:])
    assert nav.explain()["escape"]["count"] == 0  # held still 30 s: no stall, no no-progress
    cyc = loop.cycle()  # the navigator drives again: it hears so on the next cycle
    assert not cyc.observation.in_control and loop.cycle().observation.in_control
