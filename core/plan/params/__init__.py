"""Planning-layer parameters as data: JSON beside this module, loaded into a frozen dataclass."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["PARAMS_DIR", "PlanParams", "load_plan_params"]

PARAMS_DIR = Path(str(resources.files(__package__)))


@dataclass(frozen=True, slots=True)
class PlanParams:
    """What each value means, and why it is what it is: ``planner.json``'s comment."""

    cell_m: float = 0.1
    lethal_margin_m: float = 0.03
    map_explains_m: float = 0.3
    sensed_penalty: float = 40.0
    inflation_radius_m: float = 1.0
    inflation_weight: float = 4.0
    inflation_decay_per_m: float = 6.0
    frame_margin_m: float = 10.0
    replan_period_s: float = 1.0
    blocked_check_m: float = 2.0
    off_path_m: float = 0.8
    lookahead_m: float = 1.0
    lookahead_min_m: float = 0.6
    turn_shorten_deg: float = 45.0
    clear_skip_m: float = 0.3
    trust_cost_max: float = 39.0
    replan_min_interval_s: float = 0.5
    snap_m: float = 0.6
    smooth: bool = True
    heuristic_weight: float = 1.5
    car_path: str = "hybrid"
    progress_window_s: float = 15.0
    progress_min_m: float = 0.3
    clear_radius_m: float = 1.2
    max_recoveries: int = 6
    no_path_retry_s: float = 2.0
    comment: str = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"planner.{f.name}: must be a finite number >= 0, got {value}")
        if self.cell_m <= 0.0:
            raise ValueError(f"planner.cell_m: must be > 0, got {self.cell_m}")
        if self.car_path not in ("hybrid", "grid"):
            raise ValueError(f"planner.car_path: hybrid or grid, got {self.car_path!r}")
        if self.lookahead_min_m > self.lookahead_m:
            raise ValueError(
                f"planner.lookahead_min_m ({self.lookahead_min_m}) must not exceed "
                f"lookahead_m ({self.lookahead_m})"
            )


def load_plan_params(path: str | Path | None = None, **overrides: Any) -> PlanParams:
    """Load ``planner.json`` (or a file of the same format); keyword overrides win."""
    p = Path(path) if path is not None else PARAMS_DIR / "planner.json"
    data = json.loads(p.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != "nfnav-planner":
        raise ValueError(f"{p}: not an nfnav-planner parameter file")
    values = {k: v for k, v in data.items() if k not in {"format", "version"}}
    values.update(overrides)
    names = {f.name for f in fields(PlanParams)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"{p}: unknown keys {unknown}; expected some of {sorted(names)}")
    return PlanParams(**values)
