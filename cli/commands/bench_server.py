"""``nfnav bench-server``: websocket latency and traffic with many viewers (loopback only).

    nfnav bench-server [--viewers 20] [--seconds 30] [--map NAME] [--rate-hz 20] [--json]
    nfnav bench-server --soak [--viewers 50] [--seconds 600] [--map NAME] [--json]
    nfnav bench-server --replay FILE.mcap [--replay-speed 10] [--viewers 20] [--json]

Starts the console in-process on 127.0.0.1 (a free port, real-time simulator, BBFH driving
to the map's goal and restarting when it arrives), connects ``--viewers`` websocket clients
and measures, after a warm-up of 2 s: latency from each state's ``stamp_unix_s`` to its
receipt (p50/p99, ms), bytes per second per viewer, and the grid frames' share of it.
``--replay FILE.mcap``: the same viewers watch ``nfnav replay`` play the recording at
``--replay-speed`` times real time (10 by default), from the start again when it ends.

``--soak``: the long run of :mod:`server.soak` (a controller running goal after goal with
teleop bursts and map edits; prompt, slow and reconnecting viewers), printing
``loop_jitter_ms`` {p50, p99, max} (cycle starts), ``cycle_ms`` and ``cycle_end_jitter_ms``
(likewise), ``latency_ms`` {p50, p99}, ``rss_growth_mb``,
``errors``, ``dropped_viewers`` and ``reconnects``; exit status 1 when any error was
counted or a viewer was dropped.
"""

from __future__ import annotations

import argparse
import json
import secrets
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from server.replay import ReplaySource

__all__ = ["register"]

_WARMUP_S = 2.0


@dataclass(slots=True)
class _Viewer:
    latencies_ms: list[float] = field(default_factory=list)
    bytes_total: int = 0
    grid_bytes: int = 0
    messages: int = 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("bench-server", help="measure websocket latency and traffic")
    p.add_argument("--viewers", type=int, help="websocket viewers (default 20; --soak: 50)")
    p.add_argument("--seconds", type=float, help="duration (default 30; --soak: 600)")
    p.add_argument(
        "--soak",
        action="store_true",
        help="the long soak: one controller (goals, teleop bursts, map edits) and viewers "
        "of which some read slowly and some reconnect",
    )
    p.add_argument("--map", default="cluttered")
    p.add_argument("--replay", type=Path, help="watch this recording replayed instead")
    p.add_argument(
        "--replay-speed", dest="replay_speed", type=float, default=10.0, help="× real time"
    )
    p.add_argument("--rate-hz", dest="rate_hz", type=float, default=20.0)
    p.add_argument(
        "--ws-compression",
        dest="ws_compression",
        action="store_true",
        help="with the websocket's permessage-deflate on (as serve --ws-compression)",
    )
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.set_defaults(func=_bench)


async def _viewer(url: str, until: float, warm_until: float, out: _Viewer) -> None:
    import asyncio

    import websockets

    async with websockets.connect(url, subprotocols=["nfnav.v1"], max_size=None) as ws:  # type: ignore[list-item]
        while True:
            left = until - time.time()
            if left <= 0:
                return
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=left)
            except TimeoutError:
                return
            now = time.time()
            if now < warm_until:
                continue
            out.messages += 1
            if isinstance(msg, bytes):
                out.bytes_total += len(msg)
                out.grid_bytes += len(msg)
                continue
            out.bytes_total += len(msg.encode())
            data = json.loads(msg)
            if data.get("type") == "delta":
                out.latencies_ms.append((now - float(data["stamp_unix_s"])) * 1000.0)


async def _run_viewers(url: str, n: int, seconds: float, session: object) -> list[_Viewer]:
    import asyncio

    start = time.time()
    viewers = [_Viewer() for _ in range(n)]
    tasks = [_viewer(url, start + seconds, start + _WARMUP_S, v) for v in viewers]
    await asyncio.gather(*tasks)
    return viewers


def _replay(path: Path, speed: float) -> ReplaySource:
    from core.record import RecordingError
    from core.record.replay import load_timeline
    from server.replay import ReplaySource

    try:
        return ReplaySource([load_timeline(path)], speed=speed, playing=True)
    except RecordingError as exc:
        raise ValueError(f"--replay {path}: {exc}") from None


def _soak(args: argparse.Namespace) -> int:
    from server.settings import SettingsError
    from server.soak import SoakParams, run_soak

    params = SoakParams(
        viewers=50 if args.viewers is None else args.viewers,
        seconds=600.0 if args.seconds is None else args.seconds,
        map_spec=args.map,
        rate_hz=args.rate_hz,
        ws_compression=args.ws_compression,
    )
    try:
        params.check()
        result = run_soak(params)
    except (SettingsError, ValueError) as exc:
        print(f"nfnav: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        jit, lat = result["loop_jitter_ms"], result["latency_ms"]
        print(
            f"soak: {params.viewers} viewers, {params.seconds:g} s: loop jitter {jit}, cycle "
            f"{result['cycle_ms']} ms, "
            f"latency {lat} ms, RSS growth {result['rss_growth_mb']} MB, errors "
            f"{result['errors']}, dropped viewers {result['dropped_viewers']}, reconnects "
            f"{result['reconnects']}"
        )
        for line in cast(list[str], result["error_samples"]):
            print(f"  error: {line}")
    return 0 if result["errors"] == 0 and result["dropped_viewers"] == 0 else 1


def _bench(args: argparse.Namespace) -> int:
    import asyncio

    import numpy as np
    import uvicorn

    from server.app import create_app, uvicorn_config
    from server.settings import SettingsError, load_settings

    if args.soak:
        return _soak(args)
    args.viewers = 20 if args.viewers is None else args.viewers
    args.seconds = 30.0 if args.seconds is None else args.seconds
    if args.viewers < 1 or args.seconds <= _WARMUP_S:
        print(f"nfnav: error: give --viewers >= 1 and --seconds > {_WARMUP_S:g}", file=sys.stderr)
        return 2
    token = secrets.token_urlsafe(12)
    try:
        settings = load_settings(
            {
                "host": "127.0.0.1",
                "port": 0,
                "map": args.map,
                "token": token,
                "ws_rate_hz": args.rate_hz,
                "ws_compression": args.ws_compression,
            },
            {},
        )
        replay = None if args.replay is None else _replay(args.replay, args.replay_speed)
        app = create_app(settings, replay)
    except (SettingsError, ValueError) as exc:
        print(f"nfnav: error: {exc}", file=sys.stderr)
        return 2
    server = uvicorn.Server(uvicorn_config(app, settings, host="127.0.0.1", port=0))
    thread = threading.Thread(target=server.run, name="bench-server", daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    session = app.state.session
    restarter = threading.Event()

    def keep_running() -> None:
        # Restart the run when the robot arrives, so the whole measurement sees motion.
        import httpx

        headers = {"Authorization": f"Bearer {token}"}
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers) as http:
            if replay is not None:
                while not restarter.wait(0.2):
                    if not replay.playing:  # at the end: from the start again
                        http.post("/api/replay/play")
                return
            http.post("/api/run/start")
            while not restarter.wait(0.5):
                if session.run_state == "finished":
                    http.post("/api/run/reset")
                    http.post("/api/run/start")

    keeper = threading.Thread(target=keep_running, daemon=True)
    keeper.start()
    url = f"ws://127.0.0.1:{port}/ws?rate_hz={args.rate_hz}"
    try:
        viewers = asyncio.run(_run_viewers(url, args.viewers, args.seconds, session))
    finally:
        restarter.set()
        server.should_exit = True
        thread.join(timeout=5.0)
    measured_s = args.seconds - _WARMUP_S
    lat = np.array([x for v in viewers for x in v.latencies_ms])
    result = {
        "viewers": args.viewers,
        "seconds": args.seconds,
        "rate_hz": args.rate_hz,
        "replay": None
        if args.replay is None
        else {"file": args.replay.name, "speed": args.replay_speed},
        "latency_ms": {
            "p50": round(float(np.percentile(lat, 50)), 2) if lat.size else None,
            "p99": round(float(np.percentile(lat, 99)), 2) if lat.size else None,
        },
        "bytes_per_s_per_viewer": round(
            sum(v.bytes_total for v in viewers) / len(viewers) / measured_s, 1
        ),
        "grid_bytes_per_s_per_viewer": round(
            sum(v.grid_bytes for v in viewers) / len(viewers) / measured_s, 1
        ),
        "deltas_per_s_per_viewer": round(lat.size / len(viewers) / measured_s, 1),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{args.viewers} viewers for {args.seconds:g} s at {args.rate_hz:g} Hz: latency "
            f"p50 {result['latency_ms']['p50']} ms, p99 {result['latency_ms']['p99']} ms; "
            f"{result['bytes_per_s_per_viewer']} B/s per viewer, of which grid "
            f"{result['grid_bytes_per_s_per_viewer']} B/s"
        )
    return 0 if lat.size else 1
