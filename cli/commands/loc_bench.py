"""``nfnav loc-bench``: the position filter on the thesis's simulated cases (core.bench.loc_bench).

    nfnav loc-bench --scenario thesis-circle|heading-noise|static|far-start|static-init
                    [--filter ekf|ukf] [--seeds N] [--json] [--thesis-literal] [--real-encoders]

``--json`` prints one object: scenario, filter, x and y (each rmse_m, mae_m, thesis_metric,
thesis_reported), rmse_2d_m, settle_time_s (null: the error never stays under 1 m), crlb_m.
"""

from __future__ import annotations

import argparse
import json
import sys

from core.bench.names import LOC_SCENARIOS

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("loc-bench", help="position EKF/UKF on the thesis's simulated cases")
    p.add_argument("--scenario", required=True, help=f"one of {', '.join(LOC_SCENARIOS)}")
    p.add_argument("--filter", default="ekf", help="ekf or ukf")
    p.add_argument("--seeds", type=int, default=5, help="runs with seeds 0..N-1 (default 5)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument(
        "--thesis-literal",
        action="store_true",
        help="the thesis's filter noises and static phase instead of the fixed design",
    )
    p.add_argument(
        "--real-encoders",
        action="store_true",
        help="simulate encoders in the true body frame with plain noise (the listing rotates "
        "them by the measured heading)",
    )
    p.set_defaults(func=run)


def _bad(message: str) -> int:
    print(f"nfnav loc-bench: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    if args.scenario not in LOC_SCENARIOS:
        return _bad(f"--scenario {args.scenario!r}: choose one of {', '.join(LOC_SCENARIOS)}")
    if args.filter not in ("ekf", "ukf"):
        return _bad(f"--filter {args.filter!r}: choose ekf or ukf")
    if args.seeds < 1:
        return _bad(f"--seeds {args.seeds}: must be at least 1")
    from core.bench.loc_bench import loc_bench

    out = loc_bench(args.scenario, args.filter, args.seeds, args.thesis_literal, args.real_encoders)
    if args.json:
        print(json.dumps(out))
        return 0
    design = "thesis-literal" if args.thesis_literal else "fixed design"
    print(f"{out['scenario']} ({out['filter']}, {design}, {args.seeds} seed(s))")
    for axis in ("x", "y"):
        a = out[axis]
        print(
            f"  {axis}: RMSE {a['rmse_m']:.3f} m, MAE {a['mae_m']:.3f} m, thesis metric "
            f"sqrt(mean|e|) {a['thesis_metric']:.3f} (thesis reports {a['thesis_reported']:.4f})"
        )
    settle = out["settle_time_s"]
    settle_text = "never" if settle is None else f"after {settle:.2f} s"
    ratio = out["rmse_2d_m"] / out["crlb_m"] if out["crlb_m"] > 0 else float("inf")
    print(
        f"  2D RMSE {out['rmse_2d_m']:.3f} m; under 1 m for good {settle_text}; RSSI-only "
        f"bound {out['crlb_m']:.3f} m (RMSE / bound {ratio:.2f})"
    )
    return 0
