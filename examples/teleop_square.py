"""Drive a square by teleop: forward one side, turn 90 degrees left, four times, then stop.

The script holds the control lease, switches to teleop and lets the client keep the
deadman alive while it steers on the robot's pose from the telemetry websocket: each side
ends after ``--side-m`` metres, each turn after a quarter turn of heading (the last fifth
of each at a third of the speed, so as not to overshoot). Turns are arcs
(forward speed with a turn rate), which a car-like robot can drive as well as a P3-AT.
At the end the robot is stopped (mode stop), the lease released, and the final pose printed
as one JSON line: {"x_m", "y_m", "heading_rad", "travelled_m" (the path driven),
"offset_m" (how far from where it began), "speed_mps", "mode"}.

    python examples/teleop_square.py --url http://127.0.0.1:8000 --token T --side-m 1.0
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from client import Client, NfnavError, Telemetry, TeleopSession
from client.models import PoseOut, StateOut, path_length_m

POLL_S = 0.02
SLOW_FRACTION = 0.2  # the last fifth of a side or a turn is driven at a third of the speed


def wrap(angle_rad: float) -> float:
    return math.atan2(math.sin(angle_rad), math.cos(angle_rad))


def forward(tel: Telemetry, drive: TeleopSession, args: argparse.Namespace) -> None:
    """One side: drive until ``side_m`` from where it began (by the telemetry's pose)."""
    start = tel.next_state(timeout_s=args.leg_timeout_s).pose_true
    drive.send(args.speed_mps, 0.0)
    slow = False
    for state in tel.states(duration_s=args.leg_timeout_s):
        p = state.pose_true
        left_m = args.side_m - math.dist((p.x_m, p.y_m), (start.x_m, start.y_m))
        if left_m <= 0.0:
            return
        if not slow and left_m < SLOW_FRACTION * args.side_m:
            slow = True
            drive.send(args.speed_mps / 3.0, 0.0)
    raise NfnavError(f"the side did not finish within {args.leg_timeout_s:g} s (blocked?)")


def turn_left(tel: Telemetry, drive: TeleopSession, args: argparse.Namespace) -> None:
    """A quarter turn to the left, as an arc (the same radius when slowing down)."""
    last = tel.next_state(timeout_s=args.leg_timeout_s).pose_true.heading_rad
    turned_rad = 0.0
    drive.send(args.turn_speed_mps, args.turn_rate_radps)
    slow = False
    for state in tel.states(duration_s=args.leg_timeout_s):
        heading = state.pose_true.heading_rad
        turned_rad += wrap(heading - last)
        last = heading
        left_rad = math.pi / 2 - turned_rad
        if left_rad <= 0.0:
            return
        if not slow and left_rad < SLOW_FRACTION * math.pi / 2:
            slow = True
            drive.send(args.turn_speed_mps / 3.0, args.turn_rate_radps / 3.0)
    raise NfnavError(f"the turn did not finish within {args.leg_timeout_s:g} s (blocked?)")


def settle(nav: Client, timeout_s: float) -> StateOut:
    """The state once the robot has come to rest (or after ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    state = nav.get_state()
    while abs(state.speed_mps) > 1e-3 and time.monotonic() < deadline:
        time.sleep(POLL_S)
        state = nav.get_state()
    return state


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", required=True, help="the console, e.g. http://127.0.0.1:8000")
    ap.add_argument("--token", required=True, help="the token printed by nfnav serve")
    ap.add_argument("--map", help="load this stored map first (the robot at its start)")
    ap.add_argument("--side-m", type=float, default=1.0)
    ap.add_argument("--speed-mps", type=float, default=0.4, help="along a side")
    ap.add_argument("--turn-speed-mps", type=float, default=0.3, help="forward speed in a turn")
    ap.add_argument("--turn-rate-radps", type=float, default=0.6, help="left positive")
    ap.add_argument("--pace", help="simulator pace while driving: 1, a factor, or max")
    ap.add_argument("--leg-timeout-s", type=float, default=60.0, help="wall time per leg")
    ap.add_argument("--take-over", action="store_true", help="take the lease from its holder")
    args = ap.parse_args(argv)
    try:
        with Client(args.url, args.token, client_id="teleop-square") as nav:
            if args.map:
                nav.load_map(args.map)
            previous_pace = nav.get_run().speed
            if args.pace:
                nav.set_speed(args.pace)
            begin = nav.get_state()
            start: PoseOut = begin.pose_true
            try:
                with (
                    nav.teleop_session(name="teleop-square", take_over=args.take_over) as drive,
                    nav.telemetry(rate_hz=50) as tel,
                ):
                    for side in range(4):
                        forward(tel, drive, args)
                        turn_left(tel, drive, args)
                        print(f"side {side + 1} done", flush=True)
                    drive.halt()
            finally:
                nav.stop()  # stop always wins, even if a leg failed
            final = settle(nav, timeout_s=10.0)
            traj = nav.get_trajectory()
            keep = [i for i, t in enumerate(traj.time_s) if t >= begin.time_s]
            travelled_m = path_length_m(
                traj.model_copy(
                    update={"x_m": [traj.x_m[i] for i in keep], "y_m": [traj.y_m[i] for i in keep]}
                )
            )
            if args.pace:
                nav.set_speed(previous_pace)
    except NfnavError as exc:
        print(f"teleop_square: {exc}", file=sys.stderr)
        return 1
    p = final.pose_true
    print(
        json.dumps(
            {
                "x_m": p.x_m,
                "y_m": p.y_m,
                "heading_rad": p.heading_rad,
                "travelled_m": round(travelled_m, 4),
                "offset_m": round(math.dist((p.x_m, p.y_m), (start.x_m, start.y_m)), 4),
                "speed_mps": final.speed_mps,
                "mode": final.mode,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
