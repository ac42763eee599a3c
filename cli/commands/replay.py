"""``nfnav replay``: a recording played back in the console.

    nfnav replay FILE.mcap [FILE2.mcap] [--host 127.0.0.1] [--port 8000] [--speed K]
                 [--token T] [--play]

Starts the console (the same page, REST API and websocket as ``nfnav serve``) showing the
recording, ``nfnav run --record FILE.mcap``'s or the console's Record button's: the map, the
robot and its trail, sonar, laser, grid, plan, explain and plots, cycle by cycle, with a
timeline panel (play, pause, speed, a slider, step back and forward, the events as
markers). ``FILE2.mcap`` plays beside it at the same time since its start: its trajectory is
drawn on the first file's map and its speed and heading overlaid on the plots.

It opens paused at the first cycle (``--play``: playing); ``--speed K`` is the playback's
factor of real time, 0.1 to 20. The URL printed carries the token, as ``nfnav serve``'s;
playback controls need it (and the lease), watching does not from this machine. The routes
that act on a robot (run, mode, teleop, map edits, recording, parameters) answer 409 here.
Ctrl-C or SIGTERM ends it. Exit status 2, with what to change, for a missing file, one that
is not an MCAP file, or one without the navigator's ``/nav/state`` channel.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING

from cli.args import UsageError

if TYPE_CHECKING:
    from core.record.replay import Timeline

__all__ = ["register"]

#: Recordings played at once: one shown, one beside it.
MAX_FILES = 2


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "replay", help="play a recording (run --record, the Record button) in the console"
    )
    p.add_argument("files", nargs="+", metavar="FILE.mcap", help="the recording (and a second)")
    p.add_argument("--host", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", help="console TCP port (default 8000; 0 picks a free one)")
    p.add_argument("--token", help="control token (default: generated and printed)")
    p.add_argument(
        "--speed", type=float, default=1.0, help="playback speed, × real time (0.1 to 20)"
    )
    p.add_argument("--play", action="store_true", help="start playing (default: paused)")
    p.set_defaults(func=cmd_replay)


def _timelines(files: list[str]) -> list[Timeline]:
    from core.record import RecordingError
    from core.record.replay import load_timeline

    if len(files) > MAX_FILES:
        raise UsageError(
            f"{len(files)} recordings given: replay shows one, and a second beside it; give "
            f"at most {MAX_FILES}"
        )
    out = []
    for name in files:
        try:
            timeline = load_timeline(name)
        except RecordingError as exc:
            raise UsageError(str(exc)) from None
        if timeline.recording.truncated:
            print(
                f"nfnav: note: {name} was cut short; replaying up to its last complete chunk "
                f"({timeline.recording.stopped_at})",
                file=sys.stderr,
            )
        out.append(timeline)
    return out


def cmd_replay(args: argparse.Namespace) -> int:
    import uvicorn

    from cli.commands.serve import listening_socket, note_if_page_missing
    from core.nav.registry import controller_names
    from server.app import create_app, uvicorn_config
    from server.replay import ReplaySource, speed_problem
    from server.settings import SettingsError, load_settings

    problem = speed_problem(args.speed)
    if problem is not None:
        raise UsageError(f"--speed: {problem}")
    timelines = _timelines(list(args.files))
    first = timelines[0]
    controller = first.controller if first.controller in controller_names() else "bbfh"
    planner = first.meta.get("planner")
    flags: dict[str, object] = {
        "host": args.host,
        "port": args.port,
        "token": args.token,
        "backend": "sim",  # the session under the replay never runs; no robot is connected
        "controller": controller,
        "planner": planner if planner in ("none", "grid", "map") else "map",
        "viser": "off",  # the 3D view shows the live session's robot, not the recording
    }
    try:
        settings = load_settings(flags, dict(os.environ))
        replay = ReplaySource(timelines, speed=args.speed, playing=args.play)
        app = create_app(settings, replay)
    except (SettingsError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    try:
        sock = listening_socket(settings.host, settings.port)
    except OSError as exc:
        app.state.session.backend.close()
        raise UsageError(
            f"cannot listen on {settings.host}:{settings.port}: {exc}; choose another --port "
            "(0 picks a free one)"
        ) from None
    port = sock.getsockname()[1]
    host = settings.host if ":" not in settings.host else f"[{settings.host}]"
    url = f"http://{host}:{port}/"
    print(f"nfnav console: {url}?token={settings.token}", flush=True)
    print(f"control token: {settings.token}" + (" (generated)" if settings.token_generated else ""))
    for t in timelines:
        print(
            f"replaying {t.name}: {t.cycles} cycles, {t.start_s:.1f} to {t.end_s:.1f} s, "
            f"{t.controller or '?'} on {t.robot.name}, map {t.map.name} (from {t.map_from}), "
            f"{len(t.markers())} events",
            flush=True,
        )
    if len(timelines) > 1 and timelines[1].map.name != first.map.name:
        print(
            f"nfnav: note: {timelines[1].name} was recorded on map {timelines[1].map.name}; it "
            f"is drawn on {first.map.name}",
            file=sys.stderr,
        )
    note_if_page_missing(settings)
    with _quiet_stop() as stopped_by:
        uvicorn.Server(uvicorn_config(app, settings)).run(sockets=[sock])
    if stopped_by:
        with contextlib.suppress(OSError):  # whoever read our output may be gone already
            name = signal.Signals(stopped_by[0]).name
            print(f"nfnav replay: stopped ({name})", file=sys.stderr, flush=True)
    return 0


@contextlib.contextmanager
def _quiet_stop() -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM end the replay with exit status 0: uvicorn shuts down on either,
    then raises the signal again for the handler that was there before, which is this one
    (it notes the signal) instead of the default (which would kill the process with it)."""
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    previous = {
        sig: signal.signal(sig, lambda signum, _frame: caught.append(signum))
        for sig in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        yield caught
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
