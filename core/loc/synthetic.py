"""The thesis's position simulation (annex A.3) as a seeded generator, and its five cases.

Truth (world frame x east, y north; SI): the circle
x = c_x + r sin(2π f t), y = c_y + r cos(2π f t) with r = 5 m, c = (5, 5), f = 0.05 Hz,
sampled every T = 0.05 s for 50 s (clockwise, 1.57 m/s), or a robot standing still.
Heading ψ = atan2(v_y, v_x) (CCW from east; the listing takes the direction of consecutive
points, the same up to half a step).

Sensors, as the listing:
* accelerometer: world acceleration + N(0, 0.05²) per axis (the listing feeds it as the input
  u of the filter directly);
* heading: ψ + N(0, σ_ψ²), σ_ψ = 0.05 rad (0.5 in the heading-noise case);
* encoders: wheel speeds of a skid-steer base (P3-AT wheel radius and track) counted in ticks
  of 2π/2000 rad, averaged to the forward speed; the listing then adds N(0, 0.05²) to the world
  velocity and rotates it into the body frame by the *measured* heading
  (``encoder_frame="measured_heading"``). There the heading error cancels between simulation
  and filter, which is why heading noise barely hurts in the thesis; ``"true_heading"`` rotates
  by the true heading, as real encoders would;
* RSSI: 4 APs at (±15, ±15), P0 = -25 dBm, γ = 2, + N(0, 3²) dB, one reading per AP per step.
The listing rescales every noise series to exactly zero sample mean and the nominal standard
deviation (``standardise_noise``).

Cases (:func:`position_cases`): ``circle`` (start estimate (4.8593, 7.0954), the listing's
initial state), ``circle_heading_noise`` (σ_ψ = 0.5), ``static`` (still at (5, 5)),
``circle_far_start`` (start estimate (0, 0)) and ``circle_static_init`` (10 s still at the
circle's start from (0, 0), then the circle from the position found). The thesis does not state
the far start or the static case's start: these are choices. :func:`run_position_case` runs a
case and reports true RMSE, MAE, the thesis's sqrt(mean|e|) and the settle time beside the
thesis's own figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from core.loc.errors import ConfigurationError
from core.loc.position import (
    FilterKind,
    PositionFilter,
    StaticInitialisation,
    StaticInitParams,
    make_position_filter,
)
from core.loc.position_model import PositionFilterParams
from core.maps.model import AccessPoint
from core.types import FloatArray

__all__ = [
    "PositionCase",
    "SyntheticConfig",
    "SyntheticRun",
    "ThesisFigures",
    "generate",
    "position_cases",
    "position_errors",
    "run_filter",
    "run_position_case",
    "thesis_access_points",
]


def thesis_access_points() -> tuple[AccessPoint, ...]:
    """The four APs of listing A.3 (P0 = -25 dBm, γ = 2, σ = 3 dB)."""
    corners = ((-15.0, -15.0), (-15.0, 15.0), (15.0, -15.0), (15.0, 15.0))
    return tuple(
        AccessPoint(f"ap{i + 1}", x, y, p0_dbm=-25.0, gamma=2.0, sigma_db=3.0)
        for i, (x, y) in enumerate(corners)
    )


@dataclass(frozen=True, slots=True)
class SyntheticConfig:
    duration_s: float = 50.0
    dt_s: float = 0.05
    radius_m: float = 5.0
    centre_xy_m: tuple[float, float] = (5.0, 5.0)
    frequency_hz: float = 0.05
    static_xy_m: tuple[float, float] | None = None
    velocity_noise_mps: float = 0.05
    accel_noise_mps2: float = 0.05
    heading_noise_rad: float = 0.05
    encoder_pulses_per_rev: int = 2000
    wheel_radius_m: float = 0.1105
    track_m: float = 0.588
    encoder_frame: Literal["measured_heading", "true_heading"] = "measured_heading"
    standardise_noise: bool = True
    access_points: tuple[AccessPoint, ...] = field(default_factory=thesis_access_points)


@dataclass(frozen=True, slots=True, eq=False)
class SyntheticRun:
    """Truth and sensor arrays, one row per sample (n samples).

    ``encoder_z`` is (z1 lateral, z2 forward) as the position filter takes it,
    ``wheel_mps`` the quantised (left, right) wheel speeds, ``rssi_dbm`` one column per AP.
    """

    config: SyntheticConfig
    time_s: FloatArray
    truth_xy_m: FloatArray
    truth_velocity_mps: FloatArray
    truth_heading_rad: FloatArray
    accel_xy_mps2: FloatArray
    heading_rad: FloatArray
    encoder_z_mps: FloatArray
    wheel_mps: FloatArray
    rssi_dbm: FloatArray

    @property
    def n(self) -> int:
        return int(self.time_s.shape[0])


def _noise(
    rng: np.random.Generator, sigma: float, shape: tuple[int, ...], standardise: bool
) -> FloatArray:
    w = rng.standard_normal(shape)
    if standardise and shape[0] > 1:
        # Listing A.3: w = σ (w - mean(w)) / std(w), per series.
        w = (w - w.mean(axis=0)) / w.std(axis=0, ddof=1)
    out: FloatArray = sigma * w
    return out


def _truth(config: SyntheticConfig, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    n = t.shape[0]
    if config.static_xy_m is not None:
        xy = np.tile(np.asarray(config.static_xy_m, dtype=np.float64), (n, 1))
        return xy, np.zeros((n, 2)), np.zeros((n, 2))
    w = 2.0 * math.pi * config.frequency_hz
    r = config.radius_m
    cx, cy = config.centre_xy_m
    s, c = np.sin(w * t), np.cos(w * t)
    xy = np.column_stack([cx + r * s, cy + r * c])
    vel = np.column_stack([r * w * c, -r * w * s])
    acc = np.column_stack([-r * w * w * s, -r * w * w * c])
    return xy, vel, acc


def _wheel_speeds(config: SyntheticConfig, speed: FloatArray, yaw_rate: FloatArray) -> FloatArray:
    """Quantised (left, right) wheel speeds from encoder tick counts over each step."""
    half_track = 0.5 * config.track_m
    true_wheels = np.column_stack([speed - yaw_rate * half_track, speed + yaw_rate * half_track])
    tick_m = config.wheel_radius_m * 2.0 * math.pi / config.encoder_pulses_per_rev
    distance = np.cumsum(true_wheels * config.dt_s, axis=0)
    ticks = np.floor(distance / tick_m + 1e-9)
    counts = np.diff(ticks, axis=0, prepend=np.zeros((1, 2)))
    out: FloatArray = counts * tick_m / config.dt_s
    return out


def generate(config: SyntheticConfig, rng: np.random.Generator) -> SyntheticRun:
    """Draw one run of truth and sensor data."""
    n = round(config.duration_s / config.dt_s) + 1
    t: FloatArray = np.arange(n, dtype=np.float64) * config.dt_s
    std = config.standardise_noise
    xy, vel, acc = _truth(config, t)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    moving = speed > 1e-9
    heading = np.where(moving, np.arctan2(vel[:, 1], vel[:, 0]), 0.0)
    yaw_rate = np.zeros(n)
    if config.static_xy_m is None:
        yaw_rate[:] = -2.0 * math.pi * config.frequency_hz  # clockwise circle
    accel_meas = acc + _noise(rng, config.accel_noise_mps2, (n, 2), std)
    heading_meas = heading + _noise(rng, config.heading_noise_rad, (n,), std)
    wheels = _wheel_speeds(config, speed, yaw_rate)
    quantisation = wheels.mean(axis=1) - speed
    vel_noisy = vel + _noise(rng, config.velocity_noise_mps, (n, 2), std)
    frame = heading_meas if config.encoder_frame == "measured_heading" else heading
    s, c = np.sin(frame), np.cos(frame)
    lateral = -vel_noisy[:, 0] * s + vel_noisy[:, 1] * c
    forward = vel_noisy[:, 0] * c + vel_noisy[:, 1] * s + quantisation
    aps = config.access_points
    rssi = np.empty((n, len(aps)))
    for i, ap in enumerate(aps):
        d = np.maximum(np.hypot(xy[:, 0] - ap.x_m, xy[:, 1] - ap.y_m), 0.1)
        rssi[:, i] = ap.p0_dbm - 10.0 * ap.gamma * np.log10(d)
        rssi[:, i] += _noise(rng, ap.sigma_db, (n,), std)
    return SyntheticRun(
        config=config,
        time_s=t,
        truth_xy_m=xy,
        truth_velocity_mps=vel,
        truth_heading_rad=heading,
        accel_xy_mps2=accel_meas,
        heading_rad=heading_meas,
        encoder_z_mps=np.column_stack([lateral, forward]),
        wheel_mps=wheels,
        rssi_dbm=rssi,
    )


@dataclass(frozen=True, slots=True)
class ThesisFigures:
    """What the thesis reports for a case: per axis its "RMSE" (computed in the listing as
    sqrt(mean|e|)) and MAE (m), the time after which the estimate is good (s), and the
    estimate after the static phase (m)."""

    x_sqrt_mean_abs_m: float
    x_mae_m: float
    y_sqrt_mean_abs_m: float
    y_mae_m: float
    good_after_s: float | None = None
    static_estimate_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class PositionCase:
    name: str
    description: str
    config: SyntheticConfig
    initial_xy_m: tuple[float, float]
    thesis: ThesisFigures
    static_init_s: float = 0.0


def position_cases() -> dict[str, PositionCase]:
    """The five cases of thesis 4.4.3.2 with their reported figures."""
    circle = SyntheticConfig()
    good_start = (4.8593, 7.0954)
    far_start = (0.0, 0.0)
    cases = [
        PositionCase(
            "circle",
            "circle from a good start estimate",
            circle,
            good_start,
            ThesisFigures(0.4491, 0.2017, 0.8929, 0.7973),
        ),
        PositionCase(
            "circle_heading_noise",
            "circle, heading noise 0.5 rad",
            SyntheticConfig(heading_noise_rad=0.5),
            good_start,
            ThesisFigures(0.4451, 0.6672, 0.2643, 0.5141),
        ),
        PositionCase(
            "static",
            "standing still at (5, 5)",
            SyntheticConfig(static_xy_m=(5.0, 5.0)),
            good_start,
            ThesisFigures(0.9019, 0.9497, 1.0794, 1.0389),
        ),
        PositionCase(
            "circle_far_start",
            "circle from a far start estimate (0, 0)",
            circle,
            far_start,
            ThesisFigures(1.0314, 1.0156, 1.3717, 1.1712, good_after_s=20.0),
        ),
        PositionCase(
            "circle_static_init",
            "10 s standing at the circle's start from (0, 0), then the circle",
            circle,
            far_start,
            ThesisFigures(
                0.4737,
                0.2244,
                0.6171,
                0.3808,
                good_after_s=5.0,
                static_estimate_xy_m=(4.8593, 7.0954),
            ),
            static_init_s=10.0,
        ),
    ]
    return {c.name: c for c in cases}


def run_filter(run: SyntheticRun, filt: PositionFilter) -> FloatArray:
    """Feed a run to a position filter as the listing does; return the estimates (n, 2).

    Per sample k: predict with the accelerometer, update with the encoders at the measured
    heading, then with each AP's reading. Estimate k is compared with truth k.
    """
    aps = run.config.access_points
    est = np.empty((run.n, 2))
    for k in range(run.n):
        filt.predict(run.config.dt_s, run.accel_xy_mps2[k])
        filt.update_encoders(run.encoder_z_mps[k], float(run.heading_rad[k]))
        for i, ap in enumerate(aps):
            filt.update_rssi(ap, float(run.rssi_dbm[k, i]))
        est[k] = filt.x[:2]
    return est


def position_errors(
    truth_xy_m: FloatArray, estimate_xy_m: FloatArray, time_s: FloatArray, good_m: float = 1.0
) -> dict[str, float | None]:
    """Per-axis true RMSE, MAE and the thesis's sqrt(mean|e|); 2D RMSE; settle time.

    The settle time is the first time after which the 2D error stays below ``good_m`` to the
    end (None if it is above at the end).
    """
    e = estimate_xy_m - truth_xy_m
    err_2d = np.hypot(e[:, 0], e[:, 1])
    above = np.flatnonzero(err_2d >= good_m)
    if above.size == 0:
        settle: float | None = float(time_s[0])
    elif above[-1] == err_2d.size - 1:
        settle = None
    else:
        settle = float(time_s[above[-1] + 1])
    if settle is not None:
        settle = round(settle, 9)  # time_s is k T: drop the rounding noise of the product
    out: dict[str, float | None] = {}
    for axis, col in (("x", 0), ("y", 1)):
        out[f"{axis}_rmse_m"] = float(np.sqrt(np.mean(e[:, col] ** 2)))
        out[f"{axis}_mae_m"] = float(np.mean(np.abs(e[:, col])))
        out[f"{axis}_sqrt_mean_abs_m"] = float(np.sqrt(np.mean(np.abs(e[:, col]))))
    out["rmse_2d_m"] = float(np.sqrt(np.mean(err_2d**2)))
    out["max_error_2d_m"] = float(err_2d.max())
    out["settle_time_s"] = settle
    return out


def run_position_case(
    name: str,
    filter: FilterKind = "ekf",
    seed: int = 0,
    params: PositionFilterParams | None = None,
    encoder_frame: Literal["measured_heading", "true_heading"] | None = None,
    static_method: Literal["filter", "least_squares"] = "filter",
    standardise_noise: bool | None = None,
) -> dict[str, object]:
    """Run one thesis case with a seeded generator; return metrics beside the thesis's figures.

    ``encoder_frame`` overrides the case's (the listing's "measured_heading"): "true_heading"
    makes the heading error matter, as it does on a real robot. ``static_method`` chooses how
    the static-initialisation case finds its start (thesis: "filter"). ``standardise_noise``
    overrides the listing's exact-moments noise: with it, a static phase's RSSI averages to
    the noise-free value, which flatters any averaging estimator.
    """
    cases = position_cases()
    if name not in cases:
        raise ConfigurationError(f"unknown case {name!r}: choose one of {', '.join(cases)}")
    case = cases[name]
    if encoder_frame is not None:
        case = replace(case, config=replace(case.config, encoder_frame=encoder_frame))
    if standardise_noise is not None:
        case = replace(case, config=replace(case.config, standardise_noise=standardise_noise))
    params = params or PositionFilterParams()
    rng = np.random.default_rng(seed)
    x0 = np.zeros(6)
    x0[:2] = case.initial_xy_m
    filt = make_position_filter(filter, params, x0)
    static_xy: tuple[float, float] | None = None
    if case.static_init_s > 0.0:
        cfg = case.config
        start = (cfg.centre_xy_m[0], cfg.centre_xy_m[1] + cfg.radius_m)
        still = generate(replace(cfg, duration_s=case.static_init_s, static_xy_m=start), rng)
        init = StaticInitialisation(
            StaticInitParams(duration_s=case.static_init_s, method=static_method),
            cfg.access_points,
        )
        for k in range(still.n):
            rssi = [
                (ap.name, float(still.rssi_dbm[k, i])) for i, ap in enumerate(cfg.access_points)
            ]
            if init.feed(
                filt,
                cfg.dt_s,
                rssi,
                float(still.heading_rad[k]),
                still.accel_xy_mps2[k],
                still.encoder_z_mps[k],
            ):
                break
        static_xy = init.result_xy
    run = generate(case.config, rng)
    est = run_filter(run, filt)
    thesis = case.thesis
    return {
        "case": name,
        "description": case.description,
        "filter": filter,
        "seed": seed,
        "encoder_frame": case.config.encoder_frame,
        "standardise_noise": case.config.standardise_noise,
        "static_method": static_method if case.static_init_s > 0.0 else None,
        "n_samples": run.n,
        **position_errors(run.truth_xy_m, est, run.time_s),
        "gated_rssi": filt.gated_count,
        "static_estimate_xy_m": static_xy,
        "final_xy_m": (float(est[-1, 0]), float(est[-1, 1])),
        "thesis": {
            "x_sqrt_mean_abs_m": thesis.x_sqrt_mean_abs_m,
            "x_mae_m": thesis.x_mae_m,
            "y_sqrt_mean_abs_m": thesis.y_sqrt_mean_abs_m,
            "y_mae_m": thesis.y_mae_m,
            "good_after_s": thesis.good_after_s,
            "static_estimate_xy_m": thesis.static_estimate_xy_m,
        },
    }
