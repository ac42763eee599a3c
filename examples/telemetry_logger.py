"""Log the console's telemetry (the ``/ws`` websocket) to a JSONL or CSV file.

Each message (the snapshot, then every delta) is merged into the full state and written
as one line: the whole state as JSON for ``.jsonl``, or one CSV row of the main values for
``.csv`` (seq, time_s, stamp_unix_s, run_state, mode, x_m, y_m, heading_rad, speed_mps,
turn_rate_radps, collisions, goal_reached). Stops after ``--seconds`` of wall time or
``--messages`` messages, whichever comes first. An idle session publishes nothing new:
``--start-run`` resets and starts the live map's run first (and at the end pauses it and
stops the robot).

    python examples/telemetry_logger.py --url http://127.0.0.1:8000 --token T \\
        --seconds 10 --out telemetry.jsonl
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import TextIO

from client import Client, NfnavError
from client.models import StateOut

CSV_FIELDS = (
    "seq",
    "time_s",
    "stamp_unix_s",
    "run_state",
    "mode",
    "x_m",
    "y_m",
    "heading_rad",
    "speed_mps",
    "turn_rate_radps",
    "collisions",
    "goal_reached",
)


def csv_row(state: StateOut) -> dict[str, object]:
    p = state.pose_true
    return {
        "seq": state.seq,
        "time_s": state.time_s,
        "stamp_unix_s": f"{state.stamp_unix_s:.6f}",
        "run_state": state.run_state,
        "mode": state.mode,
        "x_m": p.x_m,
        "y_m": p.y_m,
        "heading_rad": p.heading_rad,
        "speed_mps": state.speed_mps,
        "turn_rate_radps": state.turn_rate_radps,
        "collisions": state.collisions,
        "goal_reached": state.goal_reached,
    }


def log(nav: Client, out: TextIO, fmt: str, args: argparse.Namespace) -> int:
    writer = csv.DictWriter(out, fieldnames=CSV_FIELDS) if fmt == "csv" else None
    if writer is not None:
        writer.writeheader()
    count = 0
    with nav.telemetry(rate_hz=args.rate_hz) as tel:
        for state in tel.states(max_messages=args.messages, duration_s=args.seconds):
            if writer is not None:
                writer.writerow(csv_row(state))
            else:
                out.write(json.dumps(state.model_dump(mode="json")) + "\n")
            count += 1
    return count


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", required=True, help="the console, e.g. http://127.0.0.1:8000")
    ap.add_argument("--token", required=True, help="the token printed by nfnav serve")
    ap.add_argument("--out", type=Path, default=Path("telemetry.jsonl"), help=".jsonl or .csv")
    ap.add_argument("--seconds", type=float, default=10.0, help="stop after this wall time")
    ap.add_argument("--messages", type=int, help="stop after this many messages")
    ap.add_argument("--rate-hz", type=float, help="messages per second (server default 20)")
    ap.add_argument("--start-run", action="store_true", help="reset and start the run first")
    args = ap.parse_args(argv)
    fmt = "csv" if args.out.suffix.lower() == ".csv" else "jsonl"
    try:
        with Client(args.url, args.token, client_id="telemetry-logger") as nav:
            if args.start_run:
                nav.reset_run()
                nav.start_run()
            try:
                with args.out.open("w", newline="") as out:
                    count = log(nav, out, fmt, args)
            finally:
                if args.start_run:  # the run it started: paused, the robot stopped
                    nav.pause_run()
                    nav.stop()
    except NfnavError as exc:
        print(f"telemetry_logger: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {count} messages to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
