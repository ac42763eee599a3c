"""Navigator parameters as data: JSON files beside this module, loaded into frozen dataclasses."""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from core.nav.fallback import PlannerParams
from core.nav.grid import GridParams
from core.nav.sectors import SectorParams

PARAMS_DIR = Path(str(resources.files(__package__)))

ArbiterDecision = Literal["argmax", "round"]


@dataclass(frozen=True, slots=True)
class EscapeParams:
    """Escape manoeuvre (thesis fig 3.24 "retro", trigger designed here).

    Triggers, any of: boxed in (North force >= ``blocked_north_force`` while both West and
    East >= ``blocked_side_force``); stalled (moved less than ``stall_distance_m`` over
    ``stall_steps`` steps while commanding motion, e.g. pressed against an obstacle); no
    progress (the best distance to the goal improved by less than ``progress_min_m`` over
    ``progress_window_s``, the signature of a U trap). The manoeuvre: back up
    ``reverse_steps`` steps with speed and steering negated (the thesis), then, after a
    no-progress trigger, follow the wall on the side away from the goal until the robot
    is ``follow_release_margin_m`` closer to the goal than where it was trapped, or
    ``follow_max_s`` passes, or the wall has been lost (its side force below
    ``lost_wall_force`` for ``lost_wall_s``): a bug-style boundary following. ``cooldown_s``
    after an escape before another can trigger.
    """

    enabled: bool = True
    reverse_steps: int = 10
    blocked_north_force: float = 6.0
    blocked_side_force: float = 6.0
    stall_steps: int = 20
    stall_distance_m: float = 0.05
    progress_window_s: float = 25.0
    progress_min_m: float = 0.5
    follow_max_s: float = 60.0
    follow_release_margin_m: float = 0.3
    lost_wall_force: float = 1.0
    lost_wall_s: float = 4.0
    cooldown_s: float = 3.0


@dataclass(frozen=True, slots=True)
class BBFHParams:
    grid: GridParams
    sectors: SectorParams
    escape: EscapeParams
    planner: PlannerParams
    behaviour_files: dict[str, Path]
    arbiter_decision: ArbiterDecision = "argmax"
    reverse_goal_seeking: bool = False
    subgoal_distance_m: float = 2.0
    max_steering_deg: float = 30.0
    oa_side_margin: float = 0.5
    oa_flip_ratio: float = 2.0
    goal_tolerance_m: float = 0.3
    skid_turn_gain: float = 1.5
    range_median_window: int = 1
    plan_trust_front_guard_m: float = 0.3
    plan_trust_front_half_angle_deg: float = 35.0
    plan_trust_speed_factor: float = 0.5
    comment: str = ""


def _build(cls: Any, data: dict[str, Any], where: str) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; expected some of {sorted(names)}")
    return cls(**data)


def load_bbfh_params(path: str | Path | None = None, **overrides: Any) -> BBFHParams:
    """Load ``bbfh.json`` (or another file of the same format); keyword overrides win."""
    p = Path(path) if path is not None else PARAMS_DIR / "bbfh.json"
    data = json.loads(p.read_text())
    if data.get("format") != "nfnav-bbfh":
        raise ValueError(f"{p}: not an nfnav-bbfh parameter file (format={data.get('format')!r})")
    base = p.parent
    behaviour_files = {k: base / v for k, v in data["behaviours"].items()}
    top = {
        k: v
        for k, v in data.items()
        if k not in {"format", "version", "grid", "sectors", "escape", "planner", "behaviours"}
    }
    top.update(overrides)
    return BBFHParams(
        grid=_build(GridParams, data.get("grid", {}), f"{p}: grid"),
        sectors=_build(SectorParams, data.get("sectors", {}), f"{p}: sectors"),
        escape=_build(EscapeParams, data.get("escape", {}), f"{p}: escape"),
        planner=_build(PlannerParams, data.get("planner", {}), f"{p}: planner"),
        behaviour_files=behaviour_files,
        **top,
    )
