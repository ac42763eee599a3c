"""Position benchmark on the thesis's simulation (annex A.3, digest §11): ``nfnav loc-bench``.

Scenarios (names of the CLI → cases of :func:`core.loc.synthetic.position_cases`):
``thesis-circle`` (circle from the listing's start estimate), ``heading-noise`` (σ_ψ = 0.5 rad),
``static`` (standing at (5, 5)), ``far-start`` (circle from (0, 0)), ``static-init`` (10 s
standing still first, then the circle).

Filters: the fixed design (``position_design.json`` beside this module: its comment says what
differs from the thesis and why; the static phase solves a least-squares fix) or, with
``thesis_literal``, the thesis's Q, R and P0 per step and its static phase run through the
filter. The data are the listing's (encoders rotated by the measured heading, noise rescaled to
exact moments) unless ``real_encoders``: encoders in the true body frame and plain noise.

Metrics per axis (m): true RMSE, MAE and the thesis's own "RMSE", sqrt(mean |e|) (what its
listing computes), beside the figure the thesis reports; the 2D RMSE; ``settle_time_s``, the
time after which the 2D error stays under 1 m (over several seeds: the latest; None when some
run ends above 1 m). Over N seeds RMSEs are pooled (root of the mean square), MAEs averaged.

``crlb_m``: the Cramér-Rao bound on the position from the run's RSSI alone, at the true
positions of the run: sqrt(trace(J⁻¹)) with J = Σ_k Σ_i g_ik g_ikᵀ / σ_i², g_ik the gradient of
AP i's model at sample k (:mod:`core.loc.rssi`). Standing still this is exactly the bound of a
static fix from all the readings; moving, it bounds a position offset common to the whole path
(what is left to find if the encoders gave the path's shape exactly). It bounds a fix made with
all the data; a filter, which must answer at every instant with the data so far, sits above it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from core.bench.names import LOC_SCENARIOS
from core.loc.params import localiser_params_from_dict
from core.loc.position import FilterKind
from core.loc.position_model import PositionFilterParams
from core.loc.rssi import rssi_gradient
from core.loc.synthetic import generate, position_cases, run_position_case
from core.maps.model import AccessPoint
from core.types import FloatArray

__all__ = [
    "LOC_SCENARIOS",
    "PositionDesign",
    "loc_bench",
    "path_crlb_m",
]


@dataclass(frozen=True, slots=True)
class PositionDesign:
    params: PositionFilterParams
    static_method: Literal["filter", "least_squares"] = "least_squares"

    @classmethod
    def load(cls, path: str | Path | None = None) -> PositionDesign:
        file = Path(path) if path is not None else Path(__file__).with_name("position_design.json")
        data = json.loads(file.read_text())
        params = localiser_params_from_dict({"position": data.get("position", {})}).position
        method = data.get("static_method", "least_squares")
        if method not in ("filter", "least_squares"):
            raise ValueError(f"{file}: static_method must be filter or least_squares")
        return cls(params, method)

    @classmethod
    def thesis(cls) -> PositionDesign:
        return cls(PositionFilterParams(), "filter")


def path_crlb_m(aps: tuple[AccessPoint, ...], xy_m: FloatArray) -> float:
    """sqrt(trace(J⁻¹)) for RSSI of every AP at every point of ``xy_m`` (n, 2); inf if singular."""
    J = np.zeros((2, 2))
    for ap in aps:
        for x, y in xy_m:
            g = np.array(rssi_gradient(ap, float(x), float(y)))
            J += np.outer(g, g) / (ap.sigma_db * ap.sigma_db)
    if abs(float(np.linalg.det(J))) < 1e-12 * max(float(np.trace(J)) ** 2, 1e-300):
        return math.inf
    return math.sqrt(float(np.trace(np.linalg.inv(J))))


def _pooled_rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values))


def loc_bench(
    scenario: str,
    filter: FilterKind = "ekf",
    seeds: int = 1,
    thesis_literal: bool = False,
    real_encoders: bool = False,
    design: PositionDesign | None = None,
) -> dict[str, Any]:
    """Run seeds 0 … N-1 of a scenario; return the JSON object of ``nfnav loc-bench``."""
    if scenario not in LOC_SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(LOC_SCENARIOS)}")
    if filter not in ("ekf", "ukf"):
        raise ValueError(f"unknown filter {filter!r}: choose ekf or ukf")
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    d = PositionDesign.thesis() if thesis_literal else (design or PositionDesign.load())
    case_name = LOC_SCENARIOS[scenario]
    runs = [
        run_position_case(
            case_name,
            filter,
            seed=seed,
            params=d.params,
            encoder_frame="true_heading" if real_encoders else None,
            static_method=d.static_method,
            standardise_noise=False if real_encoders else None,
        )
        for seed in range(seeds)
    ]
    case = position_cases()[case_name]
    thesis = case.thesis
    out: dict[str, Any] = {"scenario": scenario, "filter": filter}

    def values(key: str) -> list[float]:
        return [float(r[key]) for r in runs]  # type: ignore[arg-type]

    for axis, reported in (("x", thesis.x_sqrt_mean_abs_m), ("y", thesis.y_sqrt_mean_abs_m)):
        out[axis] = {
            "rmse_m": round(_pooled_rms(values(f"{axis}_rmse_m")), 4),
            "mae_m": round(float(np.mean(values(f"{axis}_mae_m"))), 4),
            "thesis_metric": round(_pooled_rms(values(f"{axis}_sqrt_mean_abs_m")), 4),
            "thesis_reported": reported,
        }
    out["rmse_2d_m"] = round(_pooled_rms(values("rmse_2d_m")), 4)
    settles = [r["settle_time_s"] for r in runs]
    out["settle_time_s"] = (
        None if any(s is None for s in settles) else max(float(s) for s in settles)  # type: ignore[arg-type]
    )
    cfg = case.config
    # The path has no noise: any generator gives the same truth.
    truth = generate(cfg, np.random.default_rng(0)).truth_xy_m
    if case.static_init_s > 0.0:
        # The static phase's readings, at the circle's start, count too.
        start = (cfg.centre_xy_m[0], cfg.centre_xy_m[1] + cfg.radius_m)
        still = replace(cfg, duration_s=case.static_init_s, static_xy_m=start)
        truth = np.vstack([generate(still, np.random.default_rng(0)).truth_xy_m, truth])
    out["crlb_m"] = round(path_crlb_m(cfg.access_points, truth), 4)
    return out
