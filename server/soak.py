"""A soak of the console: one controller, many viewers, for minutes (``bench-server --soak``).

The console runs in-process on loopback (a free port, the simulator in real time). Three
kinds of client load it at once:

- **the controller** (one thread, its own HTTP connection): holds the lease, runs goal after
  goal (reset and start when a run ends), every ``teleop_every_s`` drives a teleop burst
  (``teleop_burst_s`` of commands at 10 Hz, then auto again), and every ``edit_every_s``
  adds a small obstacle to the live map or removes the one it added;
- **viewers** (websocket clients, ``viewers`` of them): most read every message; a share
  (``slow_share``) are slow readers that pause ``slow_read_s`` between messages; another
  share (``reconnect_share``) drop their connection every ``reconnect_every_s`` and open a
  new one.

Measured after ``warmup_s``: the control loop's jitter (each paced cycle's wall interval
minus the period, in ms: p50/p99/max of its magnitude), the telemetry latency of the
prompt viewers (state time-stamp to receipt, ms), the growth of this process's resident
memory, and counts of errors (server answers ≥ 500 or unexpected 4xx, websocket failures,
log records at ERROR from the server), viewers the server dropped, and reconnections.
Everything is bounded by ``seconds`` and runs on loopback only.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import secrets
import threading
import time
from array import array
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SoakParams", "run_soak"]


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


@dataclass(slots=True)
class _Tally:
    # Compact (8 bytes a value): the soak runs in the console's process and measures its memory.
    latencies_ms: array[float] = field(default_factory=lambda: array("d"))
    messages: int = 0
    errors: list[str] = field(default_factory=list)
    dropped: int = 0
    reconnects: int = 0
    http_requests: int = 0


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


async def _viewer(
    url: str, kind: str, p: SoakParams, start: float, tally: _Tally, lock: threading.Lock
) -> None:
    import websockets
    from websockets.exceptions import ConnectionClosed

    until = start + p.seconds
    warm_until = start + p.warmup_s
    while time.monotonic() < until:
        leave_at = until
        if kind == "reconnect":
            leave_at = min(until, time.monotonic() + p.reconnect_every_s)
        try:
            async with websockets.connect(
                url,
                subprotocols=["nfnav.v1"],  # type: ignore[list-item]
                max_size=None,
                open_timeout=30.0,
                # A slow reader stops reading the socket while it dawdles, so the client
                # library's own keep-alive pings would time out and drop it (the server is
                # not the one leaving): slow viewers answer the server's pings only.
                ping_interval=None if kind == "slow" else 20.0,
            ) as ws:
                while True:
                    left = leave_at - time.monotonic()
                    if left <= 0:
                        break
                    try:
                        msg = await asyncio.wait_for(ws.recv(), timeout=left)
                    except TimeoutError:
                        break
                    now_unix = time.time()
                    if kind == "slow":
                        await asyncio.sleep(p.slow_read_s)
                    if time.monotonic() < warm_until or isinstance(msg, bytes):
                        continue
                    data = json.loads(msg)
                    if data.get("type") == "delta" and kind == "prompt":
                        with lock:
                            tally.messages += 1
                            tally.latencies_ms.append(
                                (now_unix - float(data["stamp_unix_s"])) * 1000.0
                            )
        except ConnectionClosed as exc:
            with lock:
                tally.dropped += 1
                tally.errors.append(f"viewer ({kind}) connection closed: {exc}")
            return
        except (OSError, TimeoutError) as exc:
            with lock:
                tally.errors.append(f"viewer ({kind}) could not connect: {exc}")
            return
        if kind == "reconnect" and time.monotonic() < until:
            with lock:
                tally.reconnects += 1


def _control(
    base_url: str,
    token: str,
    p: SoakParams,
    start: float,
    tally: _Tally,
    lock: threading.Lock,
    done: threading.Event,
) -> None:
    import httpx

    headers = {"Authorization": f"Bearer {token}", "X-Nfnav-Client": "soak-controller"}

    def call(method: str, path: str, ok: set[int], **kw: object) -> httpx.Response | None:
        try:
            r = http.request(method, path, **kw)  # type: ignore[arg-type]
        except httpx.HTTPError as exc:
            with lock:
                tally.errors.append(f"{method} {path}: {exc}")
            return None
        with lock:
            tally.http_requests += 1
            if r.status_code not in ok:
                tally.errors.append(f"{method} {path}: {r.status_code} {r.text[:200]}")
        return r

    rng = np.random.default_rng(p.seed)
    with httpx.Client(base_url=base_url, headers=headers, timeout=30.0) as http:
        call("POST", "/api/lease", {200}, json={"name": "soak"})
        call("POST", "/api/run/start", {200})
        next_teleop = start + p.teleop_every_s
        next_edit = start + p.edit_every_s
        added: str | None = None
        world = call("GET", "/api/world", {200})
        bounds = world.json()["map"]["bounds"] if world is not None else None
        while not done.wait(0.25):
            now = time.monotonic()
            run = call("GET", "/api/run", {200})
            if run is not None and run.json().get("run_state") == "finished":
                call("POST", "/api/run/reset", {200})
                call("POST", "/api/run/start", {200})
            if now >= next_teleop:
                next_teleop = now + p.teleop_every_s
                call("PUT", "/api/mode", {200}, json={"mode": "teleop"})
                burst_end = time.monotonic() + p.teleop_burst_s
                turn = float(rng.choice([-0.6, 0.6]))
                while time.monotonic() < burst_end and not done.is_set():
                    call("POST", "/api/teleop", {200},
                         json={"speed_mps": 0.2, "turn_rate_radps": turn})  # fmt: skip
                    time.sleep(0.1)
                call("PUT", "/api/mode", {200}, json={"mode": "auto"})
                call("POST", "/api/run/start", {200})
            if now >= next_edit and bounds is not None:
                next_edit = now + p.edit_every_s
                if added is None:
                    # A small post near a corner of the map, away from most routes.
                    x = bounds["xmin"] + 0.4 + float(rng.uniform(0.0, 0.3))
                    y = bounds["ymin"] + 0.4 + float(rng.uniform(0.0, 0.3))
                    post = {"kind": "circle", "points": [[x, y]], "radius_m": 0.1}
                    r = call("POST", "/api/world/obstacles", {201}, json=post)
                    if r is not None and r.status_code == 201:
                        added = str(r.json()["id"])
                else:
                    call("DELETE", f"/api/world/obstacles/{added}", {200})
                    added = None
        call("POST", "/api/run/stop", {200})
        call("DELETE", "/api/lease", {200})


def _percentiles(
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

    from server.app import create_app
    from server.settings import load_settings

    p.check()
    token = secrets.token_urlsafe(12)
    settings = load_settings(
        {"host": "127.0.0.1", "port": 0, "map": p.map_spec, "token": token,
         "ws_rate_hz": p.rate_hz, "speed": "1"},
        {},
    )  # fmt: skip
    app = create_app(settings)
    errors_log = _ErrorLog()
    logging.getLogger().addHandler(errors_log)
    config = uvicorn.Config(
        app, host="127.0.0.1", port=0, log_level="warning", ws="websockets-sansio"
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, name="soak-server", daemon=True)
    thread.start()
    deadline = time.monotonic() + 60.0
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the console did not start within 60 s")
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    base_url = f"http://127.0.0.1:{port}"
    session = app.state.session
    tally = _Tally()
    lock = threading.Lock()
    done = threading.Event()
    start = time.monotonic()

    def control() -> None:
        try:
            _control(base_url, token, p, start, tally, lock, done)
        except Exception as exc:  # counted, never silent: the soak reports it as an error
            with lock:
                tally.errors.append(f"controller failed: {type(exc).__name__}: {exc}")

    controller = threading.Thread(target=control, name="soak-controller", daemon=True)
    controller.start()
    n_slow = round(p.viewers * p.slow_share)
    n_reconnect = round(p.viewers * p.reconnect_share)
    kinds = ["slow"] * n_slow + ["reconnect"] * n_reconnect
    kinds += ["prompt"] * (p.viewers - len(kinds))
    url = f"ws://127.0.0.1:{port}/ws?rate_hz={p.rate_hz}&token={token}"
    rss_start: list[float] = []

    async def viewers() -> None:
        async def mark_rss() -> None:
            await asyncio.sleep(p.warmup_s)
            rss_start.append(_rss_mb())

        await asyncio.gather(mark_rss(), *(_viewer(url, k, p, start, tally, lock) for k in kinds))

    try:
        asyncio.run(viewers())
    finally:
        done.set()
        controller.join(timeout=30.0)
        rss_end = _rss_mb()
        server.should_exit = True
        thread.join(timeout=10.0)
        logging.getLogger().removeHandler(errors_log)
    period_s = settings.control_period_s
    intervals = list(session.cycle_intervals_s)
    skip = int(p.warmup_s / period_s)
    jitter_ms = [abs(dt - period_s) * 1000.0 for dt in intervals[skip:]]
    errors = [*tally.errors, *errors_log.lines]
    return {
        "viewers": p.viewers,
        "seconds": p.seconds,
        "rate_hz": p.rate_hz,
        "cycles": len(intervals),
        "loop_jitter_ms": _percentiles(jitter_ms, ("p50", "p99", "max")),
        "latency_ms": _percentiles(tally.latencies_ms, ("p50", "p99")),
        "rss_growth_mb": round(rss_end - (rss_start[0] if rss_start else rss_end), 2),
        "errors": len(errors),
        "error_samples": errors[:5],
        "dropped_viewers": tally.dropped,
        "reconnects": tally.reconnects,
        "http_requests": tally.http_requests,
        "deltas_measured": tally.messages,
    }
