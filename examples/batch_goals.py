"""Run a batch of goals on one map, one run each, and write a CSV of the results.

For every goal the session is reset (the robot back at the map's first start), the goal is
set and the run started in auto mode; the script waits until the goal is reached, the run
stops, or ``--sim-time-limit-s`` of simulated time passes (then it stops the run). One CSV
row per goal: goal_x_m, goal_y_m, reached, ended, time_s, wall_time_s, path_length_m,
collisions, final_x_m, final_y_m, stop_reason and error (the server's detail when it refused
the goal, e.g. outside the map; ``ended`` is finished, stopped, time_limit, refused or
timeout).

    python examples/batch_goals.py --url http://127.0.0.1:8000 --token T \\
        --map cluttered --goal -6,-6 --goal 0,-8 --random 3 --seed 7 --out results.csv
"""

from __future__ import annotations

import argparse
import csv
import random
import sys
from pathlib import Path

from client import ApiError, Client, NfnavError, RunTimeoutError

FIELDS = (
    "goal_x_m",
    "goal_y_m",
    "reached",
    "ended",
    "time_s",
    "wall_time_s",
    "path_length_m",
    "collisions",
    "final_x_m",
    "final_y_m",
    "stop_reason",
    "error",
)


def parse_xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give X,Y in metres, e.g. -6,-6") from None
    return x, y


def random_goals(nav: Client, count: int, seed: int, margin_m: float) -> list[tuple[float, float]]:
    """``count`` goals drawn uniformly inside the live map's bounds (seeded)."""
    bounds = nav.get_world().map["bounds"]
    rng = random.Random(seed)
    return [
        (
            round(rng.uniform(bounds["xmin"] + margin_m, bounds["xmax"] - margin_m), 2),
            round(rng.uniform(bounds["ymin"] + margin_m, bounds["ymax"] - margin_m), 2),
        )
        for _ in range(count)
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", required=True, help="the console, e.g. http://127.0.0.1:8000")
    ap.add_argument("--token", required=True, help="the token printed by nfnav serve")
    ap.add_argument("--map", help="load this stored map first (default: the live map)")
    ap.add_argument("--goal", action="append", type=parse_xy, default=[], help="X,Y (repeat)")
    ap.add_argument("--random", type=int, default=0, help="add N random goals in the bounds")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random goals")
    ap.add_argument("--pace", help="simulator pace for the batch: 1, a factor, or max")
    ap.add_argument("--sim-time-limit-s", type=float, default=120.0, help="per run")
    ap.add_argument("--timeout-s", type=float, default=120.0, help="wall time per run")
    ap.add_argument("--out", type=Path, default=Path("batch_results.csv"))
    args = ap.parse_args(argv)

    try:
        with Client(args.url, args.token, client_id="batch-goals") as nav:
            if args.map:
                nav.load_map(args.map)
            if args.pace:
                nav.set_speed(args.pace)
            goals = [*args.goal, *random_goals(nav, args.random, args.seed, margin_m=1.0)]
            if not goals:
                ap.error("give at least one --goal X,Y or --random N")
            with args.out.open("w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=FIELDS)
                writer.writeheader()
                for x_m, y_m in goals:
                    row: dict[str, object] = dict.fromkeys(FIELDS, "")
                    row.update(goal_x_m=x_m, goal_y_m=y_m, reached=False)
                    try:
                        r = nav.run_to_goal(
                            x_m,
                            y_m,
                            timeout_s=args.timeout_s,
                            sim_time_limit_s=args.sim_time_limit_s,
                        )
                    except ApiError as exc:  # e.g. a goal outside the map: 422 and why
                        row.update(ended="refused", error=exc.detail)
                        nav.stop()
                    except RunTimeoutError as exc:  # the wall-clock deadline passed
                        row.update(ended="timeout", error=str(exc))
                        nav.stop()
                    else:
                        row.update(
                            reached=r.reached,
                            ended=r.ended,
                            time_s=f"{r.time_s:.2f}",
                            wall_time_s=f"{r.wall_time_s:.3f}",
                            path_length_m=f"{r.path_length_m:.3f}",
                            collisions=r.collisions,
                            final_x_m=f"{r.final_pose.x_m:.3f}",
                            final_y_m=f"{r.final_pose.y_m:.3f}",
                            stop_reason=r.stop_reason,
                        )
                    writer.writerow(row)
                    f.flush()
                    print(
                        f"goal ({x_m:g}, {y_m:g}): {row['ended']}"
                        + (f" in {row['time_s']} s" if row["time_s"] else f" ({row['error']})"),
                        flush=True,
                    )
            nav.stop()
    except NfnavError as exc:
        print(f"batch_goals: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {len(goals)} rows to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
