"""Parameters: sonar noise of the simulator and the navigator's scalar settings, versioned."""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass, replace

from fastapi import APIRouter

from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError, NotAllowedError
from server.schemas import ParamsIn, ParamsOut
from server.session import RobotSession

router = APIRouter(
    prefix="/api/params", tags=["params"], dependencies=[Viewer], responses=errors(401)
)

_Scalar = float | int | str | bool


def _nav_scalars(session: RobotSession) -> dict[str, _Scalar]:
    params = getattr(session.local_navigator, "params", None)
    if params is None or not is_dataclass(params):
        return {}
    out: dict[str, _Scalar] = {}
    for f in fields(params):
        value = getattr(params, f.name)
        if isinstance(value, bool | int | float | str) and f.name != "comment":
            out[f.name] = value
    return out


def params_out(session: RobotSession) -> ParamsOut:
    return ParamsOut(
        version=session.params_version, sim_noise=session.noise_spec, nav=_nav_scalars(session)
    )


def _check_nav(current: dict[str, _Scalar], new: dict[str, _Scalar]) -> dict[str, _Scalar]:
    unknown = sorted(set(new) - set(current))
    if unknown:
        raise InvalidInputError(f"nav: unknown keys {unknown}; expected some of {sorted(current)}")
    out: dict[str, _Scalar] = {}
    for key, value in new.items():
        old = current[key]
        if isinstance(old, bool | str):
            if type(value) is not type(old):
                raise InvalidInputError(f"nav.{key}: give a {type(old).__name__}")
            if key == "arbiter_decision" and value not in ("argmax", "round"):
                raise InvalidInputError("nav.arbiter_decision: give 'argmax' or 'round'")
            out[key] = value
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(f"nav.{key}: give a number")
        if not math.isfinite(value) or value < 0:
            raise InvalidInputError(f"nav.{key}: give a finite number >= 0 (got {value})")
        if isinstance(old, int) and not float(value).is_integer():
            raise InvalidInputError(f"nav.{key}: give a whole number")
        out[key] = int(value) if isinstance(old, int) else float(value)
    return out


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
    nav = _check_nav(_nav_scalars(session), body.nav)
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
