"""``nfnav train``: fit a behaviour network to recorded demonstrations.

    nfnav train --demos FILE.mcap [FILE.mcap ...] --behaviour NAME --out FILE.json
                [--method lse|gradient|hybrid] [--holdout 0.2] [--seed N] [--epochs N]
                [--block S] [--start FILE.json] [--json]

The demonstrations are recordings (``nfnav run --record FILE.mcap --demo-for NAME
--expert``, or a console recording with a demonstration marked: the Record bar's "demo
for:", ``POST /api/record/demo``) in which an operator or a scripted expert drove while
BBFH computed alongside. From each, the cycles marked as a demonstration for ``NAME`` in
which the navigator was overridden give pairs (that behaviour network's inputs, the
command sent in the network's output units); whole blocks of ``--block`` seconds,
``--holdout`` of them drawn with ``--seed``, are held out. The fit starts from the
hand-tuned network (or ``--start``): ``lse`` least squares on the consequents, ``gradient``
steepest descent on everything, ``hybrid`` (default) ANFIS's alternation of both
(:mod:`core.learn.fit`). It prints the RMSE of each output in its unit on the training and
held-out pairs, before and after, and writes the learned network (``nfnav-ts``, the format
of ``core/nav/params/*.json``, with those errors under ``"fit"``: :mod:`core.learn.fit_report`)
to ``--out``: give it to ``nfnav run --behaviour-params NAME=FILE``, ``nfnav serve
--behaviour-params NAME=FILE`` or a running console (``POST /api/behaviours/NAME/sets``).

Exit status: 0 when the network was written, 2 on bad input (no such file, not a
recording, no demonstration cycle for the behaviour, an unknown behaviour or method), with
a message on stderr saying what to change.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.args import UsageError
from core.nav.registry import BEHAVIOUR_NETWORKS

__all__ = ["register"]

_METHODS = ("lse", "gradient", "hybrid")


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "train", help="fit a behaviour network to recorded demonstrations (MCAP)"
    )
    p.add_argument(
        "--demos", nargs="+", required=True, metavar="FILE.mcap", help="demonstration recordings"
    )
    p.add_argument(
        "--behaviour", required=True, help=f"the network to train: {', '.join(BEHAVIOUR_NETWORKS)}"
    )
    p.add_argument(
        "--method",
        default="hybrid",
        help="lse (consequents by least squares), gradient (steepest descent) or hybrid "
        "(ANFIS: both, alternating; default)",
    )
    p.add_argument(
        "--holdout", type=float, default=0.2, help="share of time blocks held out (default 0.2)"
    )
    p.add_argument("--seed", type=int, default=0, help="draws the held-out blocks")
    p.add_argument("--epochs", type=int, default=100, help="gradient and hybrid epochs")
    p.add_argument("--block", type=float, default=10.0, help="time block length (s)")
    p.add_argument("--start", metavar="FILE.json", help="start from this network file")
    p.add_argument("--out", required=True, metavar="FILE.json", help="the learned network")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    if args.behaviour not in BEHAVIOUR_NETWORKS:
        raise UsageError(
            f"--behaviour {args.behaviour!r}: choose one of {', '.join(BEHAVIOUR_NETWORKS)}"
        )
    if args.method not in _METHODS:
        raise UsageError(f"--method {args.method!r}: choose one of {', '.join(_METHODS)}")
    if not 0.0 <= args.holdout < 1.0:
        raise UsageError(f"--holdout {args.holdout}: give a share in [0, 1), e.g. 0.2")
    if args.epochs < 0:
        raise UsageError(f"--epochs {args.epochs}: must be >= 0")
    if not args.block > 0.0:
        raise UsageError(f"--block {args.block}: must be > 0 seconds")
    out = Path(args.out)
    if out.suffix != ".json":
        raise UsageError(f"--out {args.out}: give a file name ending in .json")
    if not out.parent.is_dir():
        raise UsageError(f"--out {args.out}: the folder {out.parent} does not exist")
    for demo in args.demos:
        if not Path(demo).is_file():
            raise UsageError(f"--demos {demo}: no such file; record one with nfnav run --record")
    from core.fuzzy import FuzzyConfigError, load_network, save_network
    from core.learn import DemoError, FitParams, TrainConfig, train_from_demos
    from core.nav.behaviour_params import load_behaviour_network

    start = None
    source = ""
    if args.start:
        try:
            hand = load_network(_hand_tuned(args.behaviour))
            start = load_behaviour_network(args.behaviour, args.start, like=hand)
        except (OSError, FuzzyConfigError, ValueError) as exc:
            raise UsageError(f"--start: {exc}") from None
        source = str(args.start)
    config = TrainConfig(
        args.behaviour,
        holdout=args.holdout,
        seed=args.seed,
        block_s=args.block,
        fit=FitParams(method=args.method, epochs=args.epochs),
    )
    try:
        result = train_from_demos(args.demos, config, start=start, start_source=source)
    except DemoError as exc:
        raise UsageError(str(exc)) from None
    save_network(result.network, out, fit=result.fit_report().to_dict())
    doc = result.to_json()
    doc["out"] = str(out)
    if args.json:
        print(json.dumps(doc))
        return 0
    for note in result.demos.notes:
        print(f"nfnav: note: {note}", file=sys.stderr)
    print(
        f"{args.behaviour}: {len(result.demos)} demonstration cycles "
        f"({result.demos.duration_s:.1f} s) from {len(args.demos)} file(s); "
        f"{result.n_train} training, {result.n_held_out} held-out pairs "
        f"(blocks of {args.block:g} s, seed {args.seed}); method {args.method}"
    )
    if result.demos.skipped:
        from core.learn.demos import SKIP_REASONS

        left = ", ".join(f"{SKIP_REASONS[k]} {n}" for k, n in sorted(result.demos.skipped.items()))
        print(f"  cycles left out: {left}")
    print("  RMSE per output (its unit):        before      after")
    for part in ("train", "held_out"):
        values = result.rmse[part]
        for o, name in enumerate(result.network.outputs):
            print(
                f"    {part.replace('_', '-'):9s} {name:22s} {values['before'][o]:9.3f}  "
                f"{values['after'][o]:9.3f}"
            )
    held = result.rmse["held_out"]
    if result.n_held_out and any(a > b for a, b in zip(held["after"], held["before"], strict=True)):
        print(
            "nfnav: note: the held-out error rose for an output: the demonstrations may be too "
            "few or unlike each other",
            file=sys.stderr,
        )
    print(f"network: {out} (use: nfnav run --behaviour-params {args.behaviour}={out})")
    return 0


def _hand_tuned(behaviour: str) -> Path:
    from core.nav.params import load_bbfh_params

    return load_bbfh_params().behaviour_files[behaviour]
