"""Mode (stop / auto / teleop / behaviour locks), teleop commands, the controller and the
planner."""

from __future__ import annotations

from fastapi import APIRouter

from core.nav.registry import controller_names
from core.plan.navigator import PLANNER_MODES, behaviour_lock
from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.schemas import (
    ControllerIn,
    ControllerOut,
    ModeIn,
    ModeOut,
    PlannerIn,
    PlannerOut,
    TeleopIn,
    TeleopOut,
)
from server.session import BEHAVIOUR_LOCKS, RobotSession

router = APIRouter(prefix="/api", tags=["mode"], dependencies=[Viewer], responses=errors(401))


def mode_out(session: RobotSession) -> ModeOut:
    locks = behaviour_lock(session.navigator) is not None
    modes = ["stop", "auto", "teleop"] + ([f"lock:{b}" for b in BEHAVIOUR_LOCKS] if locks else [])
    return ModeOut(mode=session.mode, modes=modes, locks_supported=locks)


@router.get("/mode")
async def get_mode(session: SessionDep) -> ModeOut:
    return mode_out(session)


@router.put("/mode", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def put_mode(body: ModeIn, session: SessionDep, who: Actor) -> ModeOut:
    session.set_mode(body.mode, who=who)
    return mode_out(session)


@router.post("/teleop", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def teleop(body: TeleopIn, session: SessionDep, who: Actor) -> TeleopOut:
    """One teleop command; send one at least every deadman period or the robot stops."""
    cmd = session.teleop(body.speed_mps, body.turn_rate_radps, who=who)
    return TeleopOut(
        speed_mps=cmd.speed_mps,
        turn_rate_radps=cmd.turn_rate_radps,
        deadman_s=session.settings.teleop_deadman_s,
    )


@router.get("/controller")
async def get_controller(session: SessionDep) -> ControllerOut:
    return ControllerOut(name=session.controller, available=controller_names())


@router.put("/controller", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def put_controller(body: ControllerIn, session: SessionDep, who: Actor) -> ControllerOut:
    session.set_controller(body.name, who=who)
    return ControllerOut(name=session.controller, available=controller_names())


@router.get("/planner")
async def get_planner(session: SessionDep) -> PlannerOut:
    return PlannerOut(planner=session.planner, available=list(PLANNER_MODES))


@router.put("/planner", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def put_planner(body: PlannerIn, session: SessionDep, who: Actor) -> PlannerOut:
    """Switch the planning layer live: none (BBFH alone), grid (plan on what the sonars
    saw) or map (the loaded map plus what they see)."""
    session.set_planner(body.planner, who=who)
    return PlannerOut(planner=session.planner, available=list(PLANNER_MODES))
