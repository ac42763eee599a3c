"""Tuning: the BBFH networks' membership functions and the localiser's filter noises.

Both share the version counter of ``/api/params``: read, edit, write back the version you
read (a stale write is refused with 409). ``?dry_run=true`` on a PUT validates without
applying; ``.../defaults`` give the values shipped in the package; ``POST /api/params/save``
writes the current set to ``<data_dir>/params/NAME.json`` (and returns it). Semantics in
:mod:`server.tuning`.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query

from core.nav.bbfh import BBFHNavigator
from server.api.deps import Actor, SessionDep, Viewer
from server.api.responses import errors
from server.errors import NotAllowedError
from server.schemas import (
    LocaliserNoiseDefaultsOut,
    LocaliserNoiseIn,
    LocaliserNoiseOut,
    MembershipDefaultsOut,
    MembershipIn,
    MembershipOut,
    ParamsSaveIn,
    ParamsSaveOut,
    TermSpec,
)
from server.session import RobotSession
from server.tuning import (
    TermsMap,
    apply_terms,
    default_noises,
    default_terms,
    live_networks,
    noise_values,
    terms_of,
)

DryRun = Annotated[
    bool, Query(description="true: validate the edit and answer what it would give, change nothing")
]

router = APIRouter(
    prefix="/api/params", tags=["params"], dependencies=[Viewer], responses=errors(401)
)


def _check_version(session: RobotSession, version: int) -> None:
    if version != session.params_version:
        raise NotAllowedError(
            f"parameters changed since you read them (now version {session.params_version}): "
            "read them again and apply your change again"
        )


def _membership_out(session: RobotSession, terms: TermsMap | None = None) -> MembershipOut:
    if terms is None:
        terms = terms_of(live_networks(session.local_navigator, session.controller))
    return MembershipOut(
        version=session.params_version,
        controller=session.controller,
        terms=_term_specs(terms),
    )


def _term_specs(terms: TermsMap) -> dict[str, dict[str, dict[str, TermSpec]]]:
    return {
        net: {
            var: {label: TermSpec(**spec) for label, spec in by_label.items()}
            for var, by_label in by_var.items()
        }
        for net, by_var in terms.items()
    }


@router.get("/membership")
async def get_membership(session: SessionDep) -> MembershipOut:
    return _membership_out(session)


@router.get("/membership/defaults")
async def get_membership_defaults() -> MembershipDefaultsOut:
    """The hand-tuned terms shipped in the package: what the tuning panel reverts to."""
    return MembershipDefaultsOut(terms=_term_specs(default_terms()))


@router.put("/membership", responses=errors(400, 409, 413, 422))
def put_membership(
    body: MembershipIn, session: SessionDep, who: Actor, dry_run: DryRun = False
) -> MembershipOut:
    """Edit terms (only those given); the navigator is rebuilt on the edited networks.
    With ``dry_run=true`` the edit is only validated: the answer is the terms it would
    give, at the unchanged version."""
    _check_version(session, body.version)
    networks = live_networks(session.local_navigator, session.controller)
    edit: dict[str, dict[str, dict[str, dict[str, Any]]]] = {
        net: {
            var: {label: t.model_dump(exclude_none=True) for label, t in by_label.items()}
            for var, by_label in by_var.items()
        }
        for net, by_var in body.terms.items()
    }
    edited = apply_terms(networks, edit)
    if dry_run:
        return _membership_out(session, terms_of(edited))
    if edit:
        current = session.local_navigator
        assert isinstance(current, BBFHNavigator)  # live_networks refused anything else
        session.install_navigator(session.tuning.build_navigator(current, edited))
    session.params_version += 1
    session.tuning.record(session)  # with a data folder: survives a restart
    edited_terms = sorted(
        f"{net}.{var}.{label}"
        for net, by_var in edit.items()
        for var, by_label in by_var.items()
        for label in by_label
    )
    what = ", ".join(edited_terms) or "nothing changed"
    session.mark("params", f"version {session.params_version}: membership {what}", who)
    session.touch()
    return _membership_out(session)


def _noise_out(session: RobotSession) -> LocaliserNoiseOut:
    return LocaliserNoiseOut(
        version=session.params_version,
        localiser_running=session.backend.has_localiser,
        noises=noise_values(session.tuning.localiser_params),
    )


@router.get("/localiser")
async def get_localiser_noise(session: SessionDep) -> LocaliserNoiseOut:
    return _noise_out(session)


@router.get("/localiser/defaults")
async def get_localiser_noise_defaults() -> LocaliserNoiseDefaultsOut:
    """The filter noises shipped in the package: what the tuning panel reverts to."""
    return LocaliserNoiseDefaultsOut(noises=default_noises())


@router.put("/localiser", responses=errors(400, 409, 413, 422))
def put_localiser_noise(
    body: LocaliserNoiseIn, session: SessionDep, who: Actor, dry_run: DryRun = False
) -> LocaliserNoiseOut:
    """Edit filter noises; a running localiser restarts with them at the robot's pose.
    With ``dry_run=true`` the edit is only validated: the answer is the noises it would
    give, at the unchanged version."""
    _check_version(session, body.version)
    params = session.tuning.edited_localiser(dict(body.noises))
    if dry_run:
        return LocaliserNoiseOut(
            version=session.params_version,
            localiser_running=session.backend.has_localiser,
            noises=noise_values(params),
        )
    session.tuning.localiser_params = params
    session.reset_localiser()
    session.params_version += 1
    session.tuning.record(session)  # with a data folder: survives a restart
    what = ", ".join(f"{k}={v}" for k, v in sorted(body.noises.items())) or "nothing changed"
    session.mark("params", f"version {session.params_version}: localiser {what}", who)
    session.touch()
    return _noise_out(session)


@router.post("/save", responses=errors(400, 409, 413, 422))
def save_params(body: ParamsSaveIn, session: SessionDep, who: Actor) -> ParamsSaveOut:
    """The current parameter set (format ``nfnav-params``, what ``nfnav run --params FILE``
    and ``nfnav serve --params FILE`` read), written to ``<data_dir>/params/NAME.json``
    atomically when the console has a data folder (``path``; else null) and returned in
    ``params`` either way, for a download."""
    snapshot, path = session.tuning.save_set(session, body.name, overwrite=body.overwrite)
    where = str(path) if path is not None else "download only (no data folder)"
    session.mark("params", f"version {snapshot.version} saved as {body.name}: {where}", who)
    session.touch()
    return ParamsSaveOut(
        name=body.name,
        version=snapshot.version,
        path=None if path is None else str(path),
        params=snapshot.to_dict(),
    )
