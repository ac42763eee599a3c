"""The clients of a soak (``bench-server --soak``), in a process of their own.

The console's process must carry only the console: fifty websocket clients decoding JSON in
it would share its interpreter lock with the control loop and its memory with the console's,
and the soak would measure the harness. :func:`server.soak.run_soak` starts this module as
a child (``python -m server.soak_load``), gives it the soak's parameters, the console's URL
and the token as one JSON object in the environment variable ``NFNAV_SOAK_JOB`` (not in
its arguments, which any local user can list), and reads one JSON object back on stdout:
the viewers' telemetry latency, their errors, drops and reconnections, and the
controller's request count. The controller and the viewers are described in :mod:`server.soak`.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
import threading
import time
from array import array
from dataclasses import dataclass, field

import numpy as np

from server.soak import JOB_VARIABLE, SoakParams, percentiles

__all__ = ["run_load"]


@dataclass(slots=True)
class _Tally:
    # Compact (8 bytes a value): fifty viewers for ten minutes.
    latencies_ms: array[float] = field(default_factory=lambda: array("d"))
    messages: int = 0
    errors: list[str] = field(default_factory=list)
    dropped: int = 0
    reconnects: int = 0
    http_requests: int = 0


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
                    if isinstance(msg, bytes):
                        continue
                    data = json.loads(msg)
                    seq = data.get("state", data).get("seq")
                    if data.get("type") in ("snapshot", "delta") and isinstance(seq, int):
                        # As the console's page does: the server then sends a slow reader
                        # the newest state when it catches up, not a backlog.
                        await ws.send(json.dumps({"type": "ack", "seq": seq}))
                    if time.monotonic() < warm_until:
                        continue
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


def run_load(p: SoakParams, base_url: str, token: str) -> dict[str, object]:
    """Run the controller and the viewers for ``p.seconds``; what they measured."""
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
    url = base_url.replace("http://", "ws://") + f"/ws?rate_hz={p.rate_hz}&token={token}"

    async def viewers() -> None:
        await asyncio.gather(*(_viewer(url, k, p, start, tally, lock) for k in kinds))

    try:
        asyncio.run(viewers())
    finally:
        done.set()
        controller.join(timeout=30.0)
    return {
        "latency_ms": percentiles(tally.latencies_ms, ("p50", "p99")),
        "errors": tally.errors,
        "dropped_viewers": tally.dropped,
        "reconnects": tally.reconnects,
        "http_requests": tally.http_requests,
        "deltas_measured": tally.messages,
    }


def main() -> None:
    job = json.loads(os.environ[JOB_VARIABLE])
    result = run_load(SoakParams(**job["params"]), job["base_url"], job["token"])
    sys.stdout.write(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
