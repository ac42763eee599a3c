"""The three example scripts, run as a user would (subprocesses) against a live server."""

from __future__ import annotations

import csv
import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

from client import Client
from tests.client.live_server import LiveServer

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RUN_DEADLINE_S = 120.0  # generous: a busy 2-core machine


def run_example(server: LiveServer, name: str, *args: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--url", server.url, "--token", server.token, *args],
        capture_output=True,
        text=True,
        timeout=RUN_DEADLINE_S,
        check=False,
    )
    assert proc.returncode == 0, f"{name} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_every_example_documents_itself() -> None:
    for name in ("batch_goals.py", "telemetry_logger.py", "teleop_square.py"):
        proc = subprocess.run(
            [sys.executable, str(EXAMPLES / name), "--help"],
            capture_output=True,
            text=True,
            timeout=RUN_DEADLINE_S,
            check=True,
        )
        assert "--url" in proc.stdout and "--token" in proc.stdout


def test_batch_goals_writes_one_row_per_goal(server: LiveServer, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    proc = run_example(
        server,
        "batch_goals.py",
        "--map",
        "cluttered",
        "--goal=-6.5,-6.5",
        "--goal=-7.5,-5.5",
        "--goal=50,0",  # outside the yard: refused, with the server's reason
        "--sim-time-limit-s",
        "40",
        "--timeout-s",
        "60",
        "--out",
        str(out),
    )
    assert f"wrote 3 rows to {out}" in proc.stdout
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(float(r["goal_x_m"]), float(r["goal_y_m"])) for r in rows] == [
        (-6.5, -6.5),
        (-7.5, -5.5),
        (50.0, 0.0),
    ]
    for row in rows[:2]:
        assert row["reached"] == "True" and row["ended"] == "finished"
        assert 0.0 < float(row["time_s"]) < 40.0
        assert 0.5 < float(row["path_length_m"]) < 10.0
        assert int(row["collisions"]) >= 0 and row["error"] == ""
        final = (float(row["final_x_m"]), float(row["final_y_m"]))
        assert math.dist(final, (float(row["goal_x_m"]), float(row["goal_y_m"]))) < 1.0
    refused = rows[2]
    assert refused["reached"] == "False" and refused["ended"] == "refused"
    assert "outside bounds" in refused["error"]


def far_goal_live(server: LiveServer) -> None:
    """Cluttered live, its goal in the far corner: a run that lasts while it is logged."""
    with Client(server.url, server.token) as nav:
        nav.load_map("cluttered")


def test_telemetry_logger_jsonl(server: LiveServer, tmp_path: Path) -> None:
    far_goal_live(server)
    out = tmp_path / "telemetry.jsonl"
    proc = run_example(
        server,
        "telemetry_logger.py",
        "--start-run",
        "--messages",
        "15",
        "--seconds",
        "30",
        "--out",
        str(out),
    )
    assert f"wrote 15 messages to {out}" in proc.stdout
    states = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(states) == 15 and all(s["type"] == "state" for s in states)
    times = [s["time_s"] for s in states]
    seqs = [s["seq"] for s in states]
    assert all(b >= a for a, b in itertools.pairwise(times)) and times[-1] > times[0]
    assert all(b > a for a, b in itertools.pairwise(seqs))
    with Client(server.url, server.token) as nav:
        run = nav.get_run()  # --start-run pauses the run it started and stops the robot
        assert run.mode == "stop" and run.run_state == "paused"


def test_telemetry_logger_csv_for_a_duration(server: LiveServer, tmp_path: Path) -> None:
    far_goal_live(server)
    out = tmp_path / "telemetry.csv"
    run_example(server, "telemetry_logger.py", "--start-run", "--seconds", "1.0", "--out", str(out))
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 2
    times = [float(r["time_s"]) for r in rows]
    assert all(b >= a for a, b in itertools.pairwise(times)) and times[-1] > times[0]
    assert {r["run_state"] for r in rows} <= {"running", "finished"}


def test_teleop_square_drives_and_stops(server: LiveServer) -> None:
    side_m = 0.5
    proc = run_example(
        server,
        "teleop_square.py",
        "--map",
        "cluttered",
        "--pace",
        "4",
        "--side-m",
        str(side_m),
        "--turn-speed-mps",
        "0.6",
        "--turn-rate-radps",
        "1.2",
    )
    lines = proc.stdout.strip().splitlines()
    assert lines[:4] == [f"side {k} done" for k in range(1, 5)]
    final = json.loads(lines[-1])
    # Four sides and four quarter arcs of about 0.5 m radius.
    assert final["travelled_m"] > 4 * side_m
    assert final["mode"] == "stop" and abs(final["speed_mps"]) < 0.01
    with Client(server.url, server.token) as nav:
        state = nav.get_state()
        assert state.mode == "stop" and state.command.speed_mps == 0.0
        assert state.lease.holder is None  # the lease was released
        assert math.isclose(state.pose_true.x_m, final["x_m"], abs_tol=0.05)
        assert nav.get_run().speed == "max"  # the pace was put back
