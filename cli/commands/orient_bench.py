"""``nfnav orient-bench``: attitude filters on a BROAD trial against Madgwick, or the static test.

    nfnav orient-bench --data FILE.mat [--filter kf|kf-adaptive|complementary|gyro|compass]
                       [--json] [--thesis-literal]
    nfnav orient-bench --static-test [--seed N] [--json] [--thesis-literal]

With ``--data`` the trial is resampled to 50 Hz and ``--json`` prints one object: trial,
filter, total_rmse_deg, heading_rmse_deg, inclination_rmse_deg and reference (the same keys
for ``ahrs``'s Madgwick, gain 0.12, run on the same data; needs the ``bench`` extra).
``--static-test`` runs the thesis's fig 4.18 instead (core.bench.static_yaw): yaw standard
deviations with R = 0.01, R = 0.6 and adaptive R on a simulated phone at rest.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from core.bench.names import ORIENT_FILTERS

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("orient-bench", help="attitude filters on BROAD data or at rest")
    p.add_argument("--data", help="a BROAD trial (.mat)")
    p.add_argument("--filter", default="kf", help=f"one of {', '.join(ORIENT_FILTERS)}")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument(
        "--thesis-literal",
        action="store_true",
        help="the thesis's Q per step, R in deg², body rates and adaptive-R signs",
    )
    p.add_argument(
        "--static-test", action="store_true", help="the thesis's static yaw test (fig 4.18)"
    )
    p.add_argument("--seed", type=int, default=0, help="with --static-test: noise seed")
    p.set_defaults(func=run)


def _bad(message: str) -> int:
    print(f"nfnav orient-bench: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    if args.static_test:
        return _static(args)
    if not args.data:
        return _bad("give --data FILE.mat (a BROAD trial) or --static-test")
    if args.filter not in ORIENT_FILTERS:
        return _bad(f"--filter {args.filter!r}: choose one of {', '.join(ORIENT_FILTERS)}")
    from core.bench.orient_bench import BenchDependencyError, load_broad, orient_bench

    path = Path(args.data)
    if not path.is_file():
        return _bad(f"--data {args.data}: no such file")
    try:
        trial = load_broad(path)
        out = orient_bench(trial, args.filter, args.thesis_literal)
    except BenchDependencyError as exc:
        return _bad(str(exc))
    except (ValueError, OSError) as exc:
        return _bad(f"--data {args.data}: {exc}")
    if args.json:
        print(json.dumps(out))
        return 0
    design = "thesis-literal" if args.thesis_literal else "fixed design"
    print(f"{out['trial']} at 50 Hz, RMSE in degrees (BROAD's metric):")
    rows: list[dict[str, Any]] = [out]
    if isinstance(out["reference"], dict):
        rows.append(out["reference"])
    for row in rows:
        label = f"{row['filter']} ({design})" if row is out else str(row["filter"])
        print(
            f"  {label:<28} total {row['total_rmse_deg']:6.3f}  heading "
            f"{row['heading_rmse_deg']:6.3f}  inclination {row['inclination_rmse_deg']:6.3f}"
        )
    return 0


def _static(args: argparse.Namespace) -> int:
    from core.bench.static_yaw import static_yaw_test

    out = static_yaw_test(seed=args.seed, thesis_literal=args.thesis_literal)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"static yaw test, {out['duration_s']:.0f} s at rest (seed {out['seed']}), std in deg:")
    for name in ("r_0.01", "r_0.6", "adaptive"):
        v = out[name]
        t = v["thesis_reported"]
        print(
            f"  {name:<9} whole {v['yaw_std_deg']:.3f} (thesis {t['yaw_std_deg']}), after "
            f"{out['settle_s']:.0f} s {v['yaw_std_after_settle_deg']:.3f} "
            f"(thesis {t['yaw_std_after_settle_deg']})"
        )
    print(f"  raw e-compass {out['compass_yaw_std_deg']:.3f}")
    return 0
