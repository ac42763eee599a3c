"""Build a planned navigator by name: the planner mode, the beam model, the parameters."""

from __future__ import annotations

from typing import Literal

from core.nav.base import Navigator
from core.plan.layers import HistogramLayer, ObstacleLayer
from core.plan.navigator import PlannedNavigator, PlannerMode
from core.plan.params import PlanParams, load_plan_params
from core.robots import RobotSpec

__all__ = ["BEAM_MODELS", "BeamModel", "make_controller", "make_layer", "make_planned"]

BeamModel = Literal["cone", "histogram"]
BEAM_MODELS: tuple[str, ...] = ("cone", "histogram")


def make_layer(robot: RobotSpec, beam_model: str = "cone") -> ObstacleLayer:
    """The obstacle layer for ``beam_model``: ``cone`` (log-odds over the whole sonar cone,
    the default) or ``histogram`` (the thesis's axis-only certainty grid)."""
    if beam_model == "histogram":
        return HistogramLayer(robot)
    if beam_model == "cone":
        from core.plan.sonar_layer import SonarOccupancyLayer

        return SonarOccupancyLayer(robot)
    raise ValueError(f"unknown beam model {beam_model!r}: choose one of {', '.join(BEAM_MODELS)}")


def make_planned(
    inner: Navigator,
    robot: RobotSpec,
    mode: PlannerMode,
    params: PlanParams | None = None,
    beam_model: str = "cone",
) -> PlannedNavigator:
    return PlannedNavigator(
        inner, robot, mode, params or load_plan_params(), make_layer(robot, beam_model)
    )


def make_controller(
    controller: str,
    robot: RobotSpec,
    planner: str = "none",
    beam_model: str = "cone",
    params: PlanParams | None = None,
) -> Navigator:
    """A controller by name (:mod:`core.nav.registry`), under a planner unless ``none``."""
    from core.nav.registry import make_navigator

    inner = make_navigator(controller, robot)
    if planner == "none":
        return inner
    if planner not in ("grid", "map"):
        raise ValueError(f"unknown planner {planner!r}: choose one of none, grid, map")
    mode: PlannerMode = "grid" if planner == "grid" else "map"
    return make_planned(inner, robot, mode, params, beam_model)
