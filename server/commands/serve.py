"""``nfnav serve``: the operator console (REST, websocket and the web client).

    nfnav serve [--host 127.0.0.1] [--port 8000] [--map FILE|NAME] [--backend sim]
                [--token T] [--speed 1|k|max] [--maps-dir DIR] [--seed N] [--noise SPEC]

Every flag has an ``NFNAV_*`` environment twin (``NFNAV_PORT``, ``NFNAV_TOKEN``, ...); a
flag wins. Without a token one is generated and printed; a non-loopback ``--host`` needs
an explicit token.
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("serve", help="run the operator console (web UI, REST, websocket)")
    p.add_argument("--host", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="TCP port (default 8000; 0 picks a free one)")
    p.add_argument("--map", help="map file or built-in name (default cluttered)")
    p.add_argument("--backend", help="robot backend: sim")
    p.add_argument("--token", help="control token (default: generated and printed)")
    p.add_argument("--speed", help="simulator pace: 1 (real time), a factor k, or max")
    p.add_argument("--maps-dir", dest="maps_dir", help="writable folder for saved maps")
    p.add_argument("--controller", help="initial controller (default bbfh)")
    p.add_argument("--robot", help="robot (default: the map's)")
    p.add_argument("--seed", type=int, help="simulator seed")
    p.add_argument("--noise", help="sonar noise: none, thesis or SPEC")
    p.add_argument(
        "--localiser", help="on: the navigator drives on the fusion localiser's estimate"
    )
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server.app import create_app
    from server.settings import SettingsError, load_settings

    flags = {
        k: getattr(args, k)
        for k in (
            "host",
            "port",
            "map",
            "backend",
            "token",
            "speed",
            "maps_dir",
            "controller",
            "robot",
            "seed",
            "noise",
            "localiser",
        )
    }
    try:
        settings = load_settings(flags, os.environ)
        app = create_app(settings)
    except (SettingsError, ValueError) as exc:
        print(f"nfnav: error: {exc}", file=sys.stderr)
        return 2
    host = settings.host if ":" not in settings.host else f"[{settings.host}]"
    url = f"http://{host}:{settings.port}/"
    print(f"nfnav console: {url}?token={settings.token}", flush=True)
    print(f"control token: {settings.token}" + (" (generated)" if settings.token_generated else ""))
    print(f"map {app.state.session.map.name}, speed {settings.speed_label}", flush=True)
    uvicorn.run(
        app, host=settings.host, port=settings.port, log_level="warning", ws="websockets-sansio"
    )
    return 0
