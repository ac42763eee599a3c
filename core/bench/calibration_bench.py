"""Magnetometer calibration benchmark: planted hard and soft iron against what one turn gives.

    python -m core.bench.calibration_bench [--seeds N] [--turns T] [--rate-deg-s R] [--json]

Each case plants a hard iron V and a soft-iron distortion S in the simulator's magnetometer
(:class:`core.sim.sensors.ImuParams`: the thesis phone's noise, 0.52 µT per axis, 50 Hz,
a 25.18 µT field with a -1° dip), turns the sensor in place ``turns`` times at ``rate``
(:func:`simulated_turn`) and fits the 2D ellipse
(:func:`core.loc.mag_calibration.fit_soft_iron_planar`).
Errors (targets: hard iron 0.5 µT, soft-iron axes 2 %):

* ``hard_iron_ut``: |V_fit - V| in the horizontal plane (V_z is not observable from a turn);
* ``axes_pct``: the largest relative error of the ellipse's semi-axes against B_h times the
  eigenvalues of S;
* ``soft_iron``: the largest element error of W⁻¹ against S / sqrt(det S) (W's scale is not
  observable);
* ``fit_ms``: the fit's wall time.

The 3D rows fit the ellipsoid (:func:`core.loc.mag_calibration.fit_soft_iron_3d`) to 1500
readings over random attitudes of a 48 µT field with a 60° dip (a sensor turned by hand),
S / cbrt(det S) in place of the 2D normalisation.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from core.loc.mag_calibration import fit_soft_iron_3d, fit_soft_iron_planar
from core.robots import load_robot
from core.sim.sensors import ImuParams, SensorParams, SensorSuite, TrueMotion
from core.types import FloatArray, Pose2D

__all__ = ["CASES", "CaseResult", "main", "run_cases", "simulated_turn", "sphere_readings"]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def _planar(a: float, b: float, c: float) -> Mat3:
    return ((a, b, 0.0), (b, c, 0.0), (0.0, 0.0, 1.0))


#: (name, V µT, S): none, mild, a rotated ellipse, and strong soft iron near the fit's limit.
CASES: tuple[tuple[str, Vec3, Mat3], ...] = (
    ("hard only", (0.0981, -1.5143, 1.1018), _planar(1.0, 0.0, 1.0)),
    ("mild", (7.5, -4.2, 1.1), _planar(1.05, 0.02, 0.96)),
    ("rotated", (-12.0, 3.0, -2.0), _planar(0.93, -0.06, 1.07)),
    ("strong", (20.0, 15.0, 0.0), _planar(1.15, 0.10, 0.88)),
)


def simulated_turn(
    hard_iron_ut: Vec3,
    soft_iron: Mat3,
    seed: int,
    turns: float = 1.1,
    rate_radps: float = math.radians(15.0),
    heading0_rad: float = 0.3,
) -> tuple[FloatArray, ImuParams]:
    """The simulator's magnetometer readings (n, 3), in order, over a turn in place."""
    imu = replace(ImuParams(), hard_iron_ut=hard_iron_ut, soft_iron=soft_iron)
    suite = SensorSuite(load_robot("p3at"), SensorParams(imu=imu), np.random.default_rng(seed))
    out = []
    dt = 1.0 / imu.rate_hz
    for i in range(int(turns * 2.0 * math.pi / rate_radps / dt)):
        t = i * dt
        pose = Pose2D(0.0, 0.0, heading0_rad + rate_radps * t)
        frame = suite.poll(TrueMotion(t, pose, 0.0, rate_radps, 0.0, rate_radps))
        if frame.imu is not None:
            out.append(frame.imu.mag_ut)
    return np.array(out), imu


def sphere_readings(
    hard_iron_ut: Vec3, soft_iron: FloatArray, n: int, seed: int, sigma_ut: float = 0.52
) -> FloatArray:
    """m = S Rᵀ B + V + noise over ``n`` random attitudes R (seeded): 48 µT, 60° dip."""
    rng = np.random.default_rng(seed)
    dip = math.radians(60.0)
    field_ned = 48.0 * np.array([math.cos(dip), 0.0, math.sin(dip)])
    body = Rotation.random(n, random_state=seed).inv().apply(field_ned)
    readings: FloatArray = body @ soft_iron.T + np.array(hard_iron_ut)
    return readings + sigma_ut * rng.standard_normal((n, 3))


@dataclass(frozen=True, slots=True)
class CaseResult:
    case: str
    kind: str
    seed: int
    readings: int
    hard_iron_ut: float
    axes_pct: float
    soft_iron: float
    rms_error_ut: float
    fit_ms: float


def _planar_case(
    name: str, hard: Vec3, soft: Mat3, seed: int, turns: float, rate: float
) -> CaseResult:
    m, imu = simulated_turn(hard, soft, seed, turns, rate)
    t0 = time.perf_counter()
    fit = fit_soft_iron_planar(m)
    fit_ms = (time.perf_counter() - t0) * 1000.0
    s = np.array(soft)[:2, :2]
    b_h = imu.field_ut * math.cos(imu.dip_rad)
    axes = b_h * np.linalg.eigvalsh(s)[::-1]
    distortion = np.linalg.inv(np.array(fit.soft_iron)[:2, :2])
    return CaseResult(
        case=name,
        kind="planar",
        seed=seed,
        readings=len(m),
        hard_iron_ut=math.hypot(fit.hard_iron_ut[0] - hard[0], fit.hard_iron_ut[1] - hard[1]),
        axes_pct=100.0 * float(np.abs(np.array(fit.semi_axes_ut) / axes - 1.0).max()),
        soft_iron=float(np.abs(distortion - s / math.sqrt(np.linalg.det(s))).max()),
        rms_error_ut=fit.rms_error_ut,
        fit_ms=fit_ms,
    )


def _sphere_case(seed: int) -> CaseResult:
    hard = (10.0, -6.0, 4.0)
    s = np.array([[1.08, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 1.02]])
    m = sphere_readings(hard, s, 1500, seed)
    t0 = time.perf_counter()
    fit = fit_soft_iron_3d(m)
    fit_ms = (time.perf_counter() - t0) * 1000.0
    axes = 48.0 * np.sort(np.linalg.eigvalsh(s))[::-1]
    distortion = np.linalg.inv(np.array(fit.soft_iron))
    return CaseResult(
        case="sphere",
        kind="3d",
        seed=seed,
        readings=len(m),
        hard_iron_ut=float(np.linalg.norm(np.array(fit.hard_iron_ut) - hard)),
        axes_pct=100.0 * float(np.abs(np.array(fit.semi_axes_ut) / axes - 1.0).max()),
        soft_iron=float(np.abs(distortion - s / np.cbrt(np.linalg.det(s))).max()),
        rms_error_ut=fit.rms_error_ut,
        fit_ms=fit_ms,
    )


def run_cases(seeds: int, turns: float, rate_radps: float) -> list[CaseResult]:
    out = [
        _planar_case(name, hard, soft, seed, turns, rate_radps)
        for name, hard, soft in CASES
        for seed in range(seeds)
    ]
    out.extend(_sphere_case(seed) for seed in range(seeds))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m core.bench.calibration_bench",
        description="planted magnetometer hard and soft iron against one simulated turn's fit",
    )
    parser.add_argument("--seeds", type=int, default=20, help="noise seeds per case")
    parser.add_argument("--turns", type=float, default=1.1, help="turns in place (>= 1)")
    parser.add_argument("--rate-deg-s", type=float, default=15.0, help="yaw rate, °/s")
    parser.add_argument("--json", action="store_true", help="one JSON object per case")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.seeds < 1 or args.turns < 1.0 or not 0.0 < args.rate_deg_s <= 100.0:
        print("error: --seeds >= 1, --turns >= 1, --rate-deg-s in (0, 100]", file=sys.stderr)
        return 2
    results = run_cases(args.seeds, args.turns, math.radians(args.rate_deg_s))
    if args.json:
        for r in results:
            print(json.dumps(asdict(r)))
        return 0
    print(
        f"{args.turns:g} turns at {args.rate_deg_s:g} °/s, {args.seeds} seeds per case "
        "(max over seeds; mean in brackets)"
    )
    print(f"{'case':<10} {'kind':<6} {'n':>5} {'hard iron µT':>18} {'axes %':>16} "
          f"{'soft iron':>18} {'fit ms':>7}")  # fmt: skip
    for case in dict.fromkeys(r.case for r in results):
        rows = [r for r in results if r.case == case]

        def stat(key: str, rows: list[CaseResult] = rows) -> str:
            values = [getattr(r, key) for r in rows]
            return f"{max(values):.4f} ({sum(values) / len(values):.4f})"

        fit_ms = sum(r.fit_ms for r in rows) / len(rows)
        print(f"{case:<10} {rows[0].kind:<6} {rows[0].readings:>5} {stat('hard_iron_ut'):>18} "
              f"{stat('axes_pct'):>16} {stat('soft_iron'):>18} {fit_ms:>7.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
