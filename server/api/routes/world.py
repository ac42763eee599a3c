"""Edits of the live map: obstacles, start pose, goal, access points.

Every edit builds a new immutable :class:`~core.maps.Map` and hands it to the session,
which gives it to the simulator (``Simulator.set_map``) and the loop before the next cycle.
"""

from __future__ import annotations

from dataclasses import replace

from fastapi import APIRouter

from core.maps import AccessPoint, Goal, Map, Obstacle, StartPose, map_to_dict
from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.map_rules import checked_map
from server.api.responses import errors
from server.errors import InvalidInputError, NotFoundError
from server.schemas import AccessPointIn, GoalIn, MoveIn, ObstacleIn, ObstacleOut, StartIn
from server.session import RobotSession

# Every edit acts on the live map of a robot session: refused in a replay console.
_EDIT = [LiveOnly]

router = APIRouter(
    prefix="/api/world", tags=["world"], dependencies=[Viewer], responses=errors(401)
)


def _checked(m: Map) -> Map:
    return checked_map(m)


def _out(session: RobotSession, o: Obstacle) -> ObstacleOut:
    return ObstacleOut(id=o.id, kind=o.kind, points=list(o.points), map_version=session.map_version)


def _find(session: RobotSession, obstacle_id: str) -> Obstacle:
    for o in session.map.obstacles:
        if o.id == obstacle_id:
            return o
    raise NotFoundError(f"no obstacle {obstacle_id!r} on the live map: GET /api/world lists them")


@router.get("")
async def get_world(session: SessionDep) -> dict[str, object]:
    """The live map as an nfnav JSON document (with its version)."""
    return {"type": "world", "map_version": session.map_version, "map": map_to_dict(session.map)}


@router.post(
    "/obstacles", status_code=201, dependencies=_EDIT, responses=errors(400, 409, 413, 422)
)
def add_obstacle(body: ObstacleIn, session: SessionDep, who: Actor) -> ObstacleOut:
    taken = {o.id for o in session.map.obstacles}
    if body.id and body.id in taken:
        raise InvalidInputError(f"obstacle id {body.id!r} is taken: leave id empty for a new one")
    oid = body.id or next(f"u{n}" for n in range(1, len(taken) + 2) if f"u{n}" not in taken)
    o = Obstacle(body.kind, tuple(body.points), body.thickness_m, body.radius_m, oid)
    new = _checked(session.map.with_obstacles((*session.map.obstacles, o)))
    session.set_map(new, who=who, what=f"obstacle {oid} added ({body.kind})")
    return _out(session, o)


@router.post(
    "/obstacles/{obstacle_id}/move",
    dependencies=_EDIT,
    responses=errors(400, 404, 409, 413, 422),
)
def move_obstacle(obstacle_id: str, body: MoveIn, session: SessionDep, who: Actor) -> ObstacleOut:
    old = _find(session, obstacle_id)
    new = replace(old, points=tuple((x + body.dx_m, y + body.dy_m) for x, y in old.points))
    obstacles = tuple(new if o.id == obstacle_id else o for o in session.map.obstacles)
    what = f"obstacle {obstacle_id} moved by ({body.dx_m:.2f}, {body.dy_m:.2f}) m"
    session.set_map(_checked(session.map.with_obstacles(obstacles)), who=who, what=what)
    return _out(session, new)


@router.delete("/obstacles/{obstacle_id}", dependencies=_EDIT, responses=errors(404, 409, 422))
def delete_obstacle(obstacle_id: str, session: SessionDep, who: Actor) -> ObstacleOut:
    old = _find(session, obstacle_id)
    obstacles = tuple(o for o in session.map.obstacles if o.id != obstacle_id)
    session.set_map(
        session.map.with_obstacles(obstacles), who=who, what=f"obstacle {obstacle_id} removed"
    )
    return _out(session, old)


@router.put("/start", dependencies=_EDIT, responses=errors(400, 409, 413, 422))
def set_start(body: StartIn, session: SessionDep, who: Actor) -> dict[str, object]:
    start = StartPose(body.name, body.x_m, body.y_m, body.heading_rad)
    _checked(session.map.with_start(start))
    session.set_start(start, who=who)
    return {"type": "start", "map_version": session.map_version, "applies": _when(session)}


def _when(session: RobotSession) -> str:
    return "now" if session.run_state == "idle" else "at the next reset"


@router.put("/goal", dependencies=_EDIT, responses=errors(400, 409, 413, 422))
def set_goal(body: GoalIn, session: SessionDep, who: Actor) -> dict[str, object]:
    new = _checked(session.map.with_goal(Goal(body.name, body.x_m, body.y_m)))
    # The goal named first is the one the session drives to.
    others = tuple(g for g in new.goals if g.name != body.name)
    new = replace(new, goals=(Goal(body.name, body.x_m, body.y_m), *others), scenarios=())
    what = f"goal moved to ({body.x_m:.2f}, {body.y_m:.2f}) m"
    session.set_map(new, new_goal=True, who=who, what=what)
    return {"type": "goal", "map_version": session.map_version, "goal_xy_m": [body.x_m, body.y_m]}


@router.post(
    "/access_points", status_code=201, dependencies=_EDIT, responses=errors(400, 409, 413, 422)
)
def add_access_point(body: AccessPointIn, session: SessionDep, who: Actor) -> dict[str, object]:
    ap = AccessPoint(body.name, body.x_m, body.y_m, body.p0_dbm, body.gamma, body.sigma_db)
    what = f"access point {ap.name} added at ({ap.x_m:.2f}, {ap.y_m:.2f}) m"
    session.set_map(_checked(session.map.with_access_point(ap)), who=who, what=what)
    return {"type": "access_point", "map_version": session.map_version, "name": ap.name}
