"""The ``nfnav`` command line: a stable, documented contract (see README).

    nfnav run          one closed-loop episode (the simulator, or a P3-AT)
    nfnav bench        sweeps of episodes over maps, robots, controllers, planners ...
    nfnav serve        the operator console (REST, websocket, web client)
    nfnav bench-server websocket latency and traffic with many viewers
    nfnav loc-bench    the position filter on the thesis's simulated cases
    nfnav orient-bench attitude filters on BROAD data, or the static yaw test
    nfnav emulate      a simulated P3-AT or sensor hub over its real protocol
    nfnav calibrate    the sensor hub's magnetometer hard iron
    nfnav export       a recording (run --record) as CSV files and plots
    nfnav replay       a recording played back in the console
    nfnav train        a behaviour network fitted to recorded demonstrations
    nfnav bench-learn  learned behaviour networks against the hand-tuned ones

Each command's usage is in its module's docstring (:mod:`cli.commands`). Exit status: 0 on
success (for ``run``: the goal was reached), 1 when a run failed, 2 on bad input (with a
message on stderr saying what to change).

Building the parser imports no algorithm, simulator or web stack (each handler imports what
it needs), so ``nfnav --help`` answers at once.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from cli.args import UsageError
from cli.commands import (
    bench,
    bench_learn,
    bench_server,
    calibrate,
    emulate,
    export,
    loc_bench,
    orient_bench,
    replay,
    run,
    serve,
    train,
)

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in the order ``nfnav --help`` lists them.
COMMANDS = (
    run,
    bench,
    serve,
    bench_server,
    loc_bench,
    orient_bench,
    emulate,
    calibrate,
    export,
    replay,
    train,
    bench_learn,
)

_COORDINATE_FLAGS = ("--start", "--goal")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nfnav", description="nfnav navigation console")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    return parser


def _join_coordinates(argv: Sequence[str]) -> list[str]:
    """``--start -3,0,0`` -> ``--start=-3,0,0``: argparse would read -3,0,0 as an option."""
    out: list[str] = []
    items = list(argv)
    i = 0
    while i < len(items):
        if items[i] in _COORDINATE_FLAGS and i + 1 < len(items) and items[i + 1][:1] == "-":
            out.append(f"{items[i]}={items[i + 1]}")
            i += 2
            continue
        out.append(items[i])
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_coordinates(sys.argv[1:] if argv is None else argv))
    try:
        code: int = args.func(args)
    except UsageError as exc:
        print(f"nfnav: error: {exc}", file=sys.stderr)
        return 2
    return code
