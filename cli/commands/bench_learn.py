"""``nfnav bench-learn``: behaviours learned from a scripted expert against the hand-tuned ones.

    nfnav bench-learn [--behaviour wall_following_left] [--method lse|gradient|hybrid]
                      [--demo-s 60] [--locked-s 60] [--max-time 300] [--robots car,p3at]
                      [--noise none] [--worlds W,...] [--wall-distance M] [--ridge R]
                      [--epochs N] [--seed N] [--workers 2] [--out DIR] [--json]

The same as ``python -m core.bench.learn_bench`` (:mod:`core.bench.learn_bench`): the
scripted expert demonstrates the behaviour (five recordings of ``--demo-s`` seconds),
``nfnav train``'s code fits the network, and the learned and hand-tuned networks run the
behaviour alone and inside the whole navigator on the built-in worlds, same runs. Prints
the held-out fit and, per network, success, collisions, time, path length, steering
variation and the behaviour's own measure (wall following: the distance to the wall).
Exit status: 0 after the benchmark, 2 on bad input.
"""

from __future__ import annotations

import argparse

from core.bench.names import add_learn_bench_arguments

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "bench-learn",
        help="behaviours learned from a scripted expert's demonstrations vs the hand-tuned ones",
    )
    add_learn_bench_arguments(p)
    p.set_defaults(func=cmd_bench_learn)


def cmd_bench_learn(args: argparse.Namespace) -> int:
    from core.bench.learn_bench import run_from_args

    return run_from_args(args)
