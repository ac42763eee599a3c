"""Parameters: sonar noise of the simulator and the navigator's scalar settings, versioned."""

from __future__ import annotations

from dataclasses import is_dataclass, replace

from fastapi import APIRouter

from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.errors import NotAllowedError
from server.schemas import ParamsIn, ParamsOut
from server.session import RobotSession
from server.tuning import check_nav_scalars, nav_scalars

router = APIRouter(
    prefix="/api/params", tags=["params"], dependencies=[Viewer], responses=errors(401)
)


def params_out(session: RobotSession) -> ParamsOut:
    return ParamsOut(
        version=session.params_version,
        sim_noise=session.noise_spec,
        nav=nav_scalars(session.local_navigator),
    )


@router.get("")
async def get_params(session: SessionDep) -> ParamsOut:
    return params_out(session)


@router.put("", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def put_params(body: ParamsIn, session: SessionDep, who: Actor) -> ParamsOut:
    """Change parameters; ``version`` must be the one you read (stale writes are refused)."""
    if body.version != session.params_version:
        raise NotAllowedError(
            f"parameters changed since you read them (now version {session.params_version}): "
            "GET /api/params and apply your change again"
        )
    nav = check_nav_scalars(nav_scalars(session.local_navigator), body.nav)
    if body.sim_noise is not None:
        session.set_noise(body.sim_noise)
    if nav:
        params = getattr(session.local_navigator, "params", None)
        assert params is not None and is_dataclass(params) and not isinstance(params, type)
        # Frozen parameters: the navigator reads them every step, so a replaced copy applies
        # from the next cycle.
        session.local_navigator.params = replace(params, **nav)  # type: ignore[attr-defined]
    session.params_version += 1
    session.tuning.record(session)  # with a data folder: survives a restart
    changes = [f"sim_noise={body.sim_noise}"] if body.sim_noise is not None else []
    changes += [f"nav.{k}={v}" for k, v in sorted(nav.items())]
    what = ", ".join(changes) or "nothing changed"
    session.mark("params", f"version {session.params_version}: {what}", who)
    session.touch()
    return params_out(session)
