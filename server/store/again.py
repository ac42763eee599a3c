"""Run a stored run again: its map, controller, planner, start and goal, then start.

The map is read by name from the map store (a built-in or a saved map), with the run's start
and goal put first (so the session starts and drives there) and its scenarios dropped. Refused
with the reason (:class:`~server.errors.NotAllowedError`, 409) on a robot (it would have to be
carried to the start), while a run is going, for another robot than the console's, for a map
that is neither built in nor saved any more, and for a run without a goal (teleop); a start or
goal the map refuses is a 422.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from core.maps import Goal, StartPose
from core.nav.registry import controller_names
from core.plan import PLANNER_MODES
from server.api.map_rules import checked_map
from server.errors import InvalidInputError, NotAllowedError, NotFoundError
from server.store.records import RunRecord

if TYPE_CHECKING:
    from server.maps_store import MapStore
    from server.session import RobotSession

__all__ = ["run_again"]


def run_again(session: RobotSession, maps: MapStore, run: RunRecord, who: str | None) -> None:
    """See the module docstring."""
    what = f"run {run.id}"
    if session.hardware:
        raise NotAllowedError(
            f"{what}: run again is for the simulator; on a robot take it to the start, set it "
            "(PUT /api/world/start) and start"
        )
    if run.robot != session.robot.name:
        raise NotAllowedError(
            f"{what} drove the {run.robot}; this console drives the {session.robot.name} "
            f"(serve --robot {run.robot})"
        )
    if run.goal is None:
        raise NotAllowedError(f"{what} had no goal (driven by hand): nothing to drive to")
    if run.controller not in controller_names() or run.planner not in PLANNER_MODES:
        raise NotAllowedError(
            f"{what} used controller {run.controller!r} and planner {run.planner!r}, which this "
            f"nfnav does not offer ({', '.join(controller_names())}; {', '.join(PLANNER_MODES)})"
        )
    try:
        stored, _builtin = maps.get(run.map)
    except NotFoundError:
        raise NotAllowedError(
            f"{what} was on map {run.map!r}, which is neither built in nor saved: save a map "
            "of that name (POST /api/maps/current/save) or load the map and start by hand"
        ) from None
    start = StartPose(
        run.start.name or "start", run.start.x_m, run.start.y_m, run.start.heading_rad
    )
    goal = Goal(run.goal.name or "goal", run.goal.x_m, run.goal.y_m)
    try:
        world_map = checked_map(replace(stored.with_start(start).with_goal(goal), scenarios=()))
    except InvalidInputError as exc:
        raise InvalidInputError(
            f"{what}: its start or goal does not fit {run.map!r}: {exc}"
        ) from None
    if session.run_state == "running" and session.mode != "stop":
        raise NotAllowedError(
            f"a run is going: stop it (POST /api/run/stop) or reset it before running {what} again"
        )
    # Loading the map resets the session (idle: the simulator's loop waits), so the switches
    # below happen between runs, each under the session's lock.
    session.load_map(world_map, who=who)
    if session.planner != run.planner:
        session.set_planner(run.planner, who=who)
    if session.controller != run.controller:
        session.set_controller(run.controller, who=who)
    session.start_run(who=who)
