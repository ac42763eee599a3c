"""The planning layer: costmap, global path, re-planning and recovery over a local controller.

``make_planned(inner, robot, mode)`` wraps any navigator (:mod:`core.nav`) so it follows a
plan on the known map (``map``) or on what its sensors have seen (``grid``); see
:mod:`core.plan.navigator`.
"""

from __future__ import annotations

from core.plan.factory import make_controller, make_planned
from core.plan.navigator import PLANNER_MODES, PlannedNavigator, PlannerMode
from core.plan.params import PlanParams, load_plan_params

__all__ = [
    "PLANNER_MODES",
    "PlanParams",
    "PlannedNavigator",
    "PlannerMode",
    "load_plan_params",
    "make_controller",
    "make_planned",
]
