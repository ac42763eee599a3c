"""A soak of the console: one controller, many viewers, for minutes (``bench-server --soak``).

The console runs in this process on loopback (a free port, the simulator in real time); its
clients run in a child process (:mod:`server.soak_load`), as a browser or a script would, so
the numbers are the console's and not the harness's. Three kinds of client load it at once:

- **the controller** (one thread, its own HTTP connection): holds the lease, runs goal after
  goal (reset and start when a run ends), every ``teleop_every_s`` drives a teleop burst
  (``teleop_burst_s`` of commands at 10 Hz, then auto again), and every ``edit_every_s``
  adds a small obstacle to the live map or removes the one it added;
- **viewers** (websocket clients, ``viewers`` of them): most read every message; a share
  (``slow_share``) are slow readers that pause ``slow_read_s`` between messages; another
  share (``reconnect_share``) drop their connection every ``reconnect_every_s`` and open a
  new one. Every viewer acknowledges each state it has handled, as the console's page does
  (:mod:`server.ws`).

Measured after ``warmup_s``: the control loop's jitter (``loop_jitter_ms``: the wall
interval from one paced cycle's start to the next's, minus the period, in ms: p50/p99/max of
its magnitude; a cycle starts when it is awake and holds the session's lock, so waking late
and waiting for the lock count), how long each cycle then held the loop (``cycle_ms``: the
cycle and the viewers' state it builds) and the jitter of the cycles' ends
(``cycle_end_jitter_ms``, which adds the spread of ``cycle_ms``), the telemetry latency of the
prompt viewers (state time-stamp to receipt, ms), the growth of the console's resident
memory (this process, which holds no client), and counts of errors (server answers ≥ 500
or unexpected 4xx, websocket failures, log records at ERROR from the server), viewers the
server dropped, and reconnections.
Everything is bounded by ``seconds`` and runs on loopback only.
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import subprocess
import sys
import threading
import time
from array import array
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["JOB_VARIABLE", "SoakParams", "percentiles", "run_soak"]

#: The environment variable that hands the clients their job.
JOB_VARIABLE = "NFNAV_SOAK_JOB"
_CLIENT_GRACE_S = 60.0  # after the soak's seconds: the clients close and report


@dataclass(frozen=True, slots=True)
class SoakParams:
    """What the soak does; the defaults are the documented 600 s, 50-viewer run."""

    viewers: int = 50
    seconds: float = 600.0
    map_spec: str = "cluttered"
    rate_hz: float = 20.0
    warmup_s: float = 5.0
    slow_share: float = 0.2
    slow_read_s: float = 0.5
    reconnect_share: float = 0.2
    reconnect_every_s: float = 15.0
    teleop_every_s: float = 30.0
    teleop_burst_s: float = 2.0
    edit_every_s: float = 10.0
    seed: int = 0
    ws_compression: bool = False  # the websocket's permessage-deflate (Settings)

    def check(self) -> None:
        if self.viewers < 1:
            raise ValueError(f"viewers must be at least 1, got {self.viewers}")
        if not self.seconds > self.warmup_s:
            raise ValueError(
                f"seconds ({self.seconds:g}) must exceed the warm-up ({self.warmup_s:g} s)"
            )
        if not (self.slow_share >= 0.0 and self.reconnect_share >= 0.0):
            raise ValueError("slow_share and reconnect_share must not be negative")
        if self.slow_share + self.reconnect_share > 1.0:
            raise ValueError("slow_share + reconnect_share must not exceed 1")


class _ErrorLog(logging.Handler):
    """Counts log records at ERROR and above from the console's own loggers."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.name.startswith(("server", "core", "uvicorn")):
            self.lines.append(f"{record.name}: {record.getMessage()}")


def _rss_mb() -> float:
    """This process's resident memory (Linux ``/proc``), MiB."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def percentiles(
    values_ms: list[float] | array[float], keys: tuple[str, ...]
) -> dict[str, float | None]:
    if not values_ms:
        return dict.fromkeys(keys)
    a = np.asarray(values_ms)
    out: dict[str, float | None] = {}
    for k in keys:
        out[k] = round(float(a.max() if k == "max" else np.percentile(a, float(k[1:]))), 2)
    return out


def run_soak(p: SoakParams) -> dict[str, object]:
    """Run the soak of the module docstring; returns the measured numbers (JSON-ready)."""
    import uvicorn

    from server.app import create_app, uvicorn_config
    from server.settings import load_settings

    p.check()
    token = secrets.token_urlsafe(12)
    settings = load_settings(
        {"host": "127.0.0.1", "port": 0, "map": p.map_spec, "token": token,
         "ws_rate_hz": p.rate_hz, "speed": "1", "ws_compression": p.ws_compression},
        {},
    )  # fmt: skip
    app = create_app(settings)
    errors_log = _ErrorLog()
    logging.getLogger().addHandler(errors_log)
    server = uvicorn.Server(uvicorn_config(app, settings, host="127.0.0.1", port=0))
    thread = threading.Thread(target=server.run, name="soak-server", daemon=True)
    thread.start()
    deadline = time.monotonic() + 60.0
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the console did not start within 60 s")
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    session = app.state.session
    job = {"params": asdict(p), "base_url": f"http://127.0.0.1:{port}", "token": token}
    # The job (with the token) goes through the environment: not visible in a process list.
    clients = subprocess.Popen(
        [sys.executable, "-m", "server.soak_load"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, JOB_VARIABLE: json.dumps(job)},
    )
    try:
        rss_start = rss_end = _rss_mb()
        if not _exited(clients, p.warmup_s):
            rss_start = _rss_mb()
        out, _ = clients.communicate(timeout=p.seconds + _CLIENT_GRACE_S)
        rss_end = _rss_mb()
    finally:
        if clients.poll() is None:
            clients.kill()
            clients.wait()
        server.should_exit = True
        thread.join(timeout=10.0)
        logging.getLogger().removeHandler(errors_log)
    if clients.returncode != 0 or not out.strip():
        raise RuntimeError(f"the soak's clients failed (exit status {clients.returncode})")
    load = json.loads(out)
    period_s = settings.control_period_s
    timing = np.array(list(session.cycle_timing_s)[int(p.warmup_s / period_s) :]).reshape(-1, 3)
    jitter_ms = list(np.abs(timing[:, 0] - period_s) * 1000.0)
    busy_ms = list(timing[:, 1] * 1000.0)
    end_jitter_ms = list(np.abs(timing[:, 2] - period_s) * 1000.0)
    errors = [*load["errors"], *errors_log.lines]
    return {
        "viewers": p.viewers,
        "seconds": p.seconds,
        "rate_hz": p.rate_hz,
        "cycles": len(timing),
        "loop_jitter_ms": percentiles(jitter_ms, ("p50", "p99", "max")),
        "cycle_ms": percentiles(busy_ms, ("p50", "p99", "max")),
        "cycle_end_jitter_ms": percentiles(end_jitter_ms, ("p50", "p99", "max")),
        "latency_ms": load["latency_ms"],
        "rss_growth_mb": round(rss_end - rss_start, 2),
        "errors": len(errors),
        "error_samples": errors[:5],
        "dropped_viewers": load["dropped_viewers"],
        "reconnects": load["reconnects"],
        "http_requests": load["http_requests"],
        "deltas_measured": load["deltas_measured"],
    }


def _exited(process: subprocess.Popen[str], within_s: float) -> bool:
    try:
        process.wait(timeout=within_s)
    except subprocess.TimeoutExpired:
        return False
    return True
