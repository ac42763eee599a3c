"""Behaviour networks: hand-tuned or learned, switched live (semantics in
:mod:`server.behaviour_sets`).

``GET /api/behaviours`` lists every network of BBFH with the set it drives on and the sets it
may (each with its membership functions, sampled for the page, and the fit error its file
carries); ``PUT /api/behaviours/{name}`` switches one (token and lease, as every control; the
next cycle steps with it); ``POST /api/behaviours/{name}/sets`` loads a network file
``nfnav train`` wrote into the running console. Both are refused (409) in a console that
replays a recording, where no navigator runs.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query

from core.fuzzy import TSNetwork
from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.behaviour_curves import input_samples, term_curves
from server.behaviour_sets import NetworkSet, parse_upload, upload_name_problem
from server.errors import InvalidInputError
from server.schemas import (
    BehaviourInputOut,
    BehaviourOut,
    BehavioursOut,
    BehaviourUseIn,
    FitOut,
    InputCurvesOut,
    NetworkSetOut,
    RmseOut,
    TermCurveOut,
)
from server.session import RobotSession

__all__ = ["behaviour_out", "router"]

router = APIRouter(
    prefix="/api/behaviours", tags=["behaviours"], dependencies=[Viewer], responses=errors(401)
)

_FILE_EXAMPLE = {
    "format": "nfnav-ts",
    "version": 2,
    "name": "goal_seeking",
    "comment": "Learned by nfnav train ...",
    "inputs": [
        {
            "name": "heading_error_deg",
            "terms": [
                {"label": "NE", "kind": "sigmoid", "params": [-20.0, -5.0]},
                {"label": "CE", "kind": "gaussian", "params": [0.0, 10.0]},
                {"label": "PO", "kind": "sigmoid", "params": [20.0, 5.0]},
            ],
        }
    ],
    "outputs": ["steering_deg"],
    "rules": [
        {"label": "R1", "if": {"heading_error_deg": "NE"}, "then": {"steering_deg": 30.0}},
        {"label": "R2", "if": {"heading_error_deg": "CE"}, "then": {"steering_deg": 0.0}},
        {"label": "R3", "if": {"heading_error_deg": "PO"}, "then": {"steering_deg": -30.0}},
    ],
    "fit": {
        "method": "hybrid",
        "outputs": ["steering_deg"],
        "rmse": {
            "train": {"before": [4.0], "after": [2.0]},
            "held_out": {"before": [4.5], "after": [2.5]},
        },
    },
}


def _fit_out(s: NetworkSet) -> FitOut | None:
    fit = s.fit
    if fit is None:
        return None
    return FitOut(
        method=fit.method,
        outputs=list(fit.outputs),
        train=RmseOut(
            before=list(fit.rmse["train"]["before"]), after=list(fit.rmse["train"]["after"])
        ),
        held_out=RmseOut(
            before=list(fit.rmse["held_out"]["before"]), after=list(fit.rmse["held_out"]["after"])
        ),
        pairs=fit.pairs,
        train_pairs=fit.train_pairs,
        held_out_pairs=fit.held_out_pairs,
        demo_s=fit.demo_s,
        demos=list(fit.demos),
    )


def behaviour_out(session: RobotSession, name: str) -> BehaviourOut:
    """One network's sets, its membership functions sampled at shared points per input."""
    sets = session.behaviour_sets
    live = session.live_network(name)
    shown: list[tuple[NetworkSet, TSNetwork]] = [
        (s, sets.network_in_view(name, s, live)) for s in sets.sets(name)
    ]
    hand = sets.hand_tuned(name)
    networks = [net for _s, net in shown]
    xs = [input_samples(networks, k) for k in range(hand.n_inputs)]
    active = sets.active(name)
    return BehaviourOut(
        name=name,
        active=active,
        in_use=live is not None,
        inputs=[BehaviourInputOut(name=v.name, x=x) for v, x in zip(hand.inputs, xs, strict=True)],
        outputs=list(hand.outputs),
        sets=[
            NetworkSetOut(
                name=s.name,
                origin=s.origin,
                active=s.name == active,
                version=net.version,
                comment=net.comment,
                loaded_by=s.loaded_by,
                fit=_fit_out(s),
                inputs=[
                    InputCurvesOut(
                        name=var.name,
                        terms=[
                            TermCurveOut(label=label, kind=kind, params=params, mu=mu)
                            for label, kind, params, mu in term_curves(net, k, xs[k])
                        ],
                    )
                    for k, var in enumerate(net.inputs)
                ],
            )
            for s, net in shown
        ],
    )


@router.get("")
async def list_behaviours(session: SessionDep) -> BehavioursOut:
    """Every network of BBFH (the behaviours and the arbiter) with its sets."""
    return BehavioursOut(
        controller=session.controller,
        version=session.params_version,
        behaviours=[behaviour_out(session, n) for n in session.behaviour_sets.names],
    )


@router.get("/{name}", responses=errors(404, 422))
async def get_behaviour(name: str, session: SessionDep) -> BehaviourOut:
    session.behaviour_sets.require(name)
    return behaviour_out(session, name)


@router.put("/{name}", dependencies=[LiveOnly], responses=errors(400, 404, 409, 413, 422))
def use_behaviour(name: str, body: BehaviourUseIn, session: SessionDep, who: Actor) -> BehaviourOut:
    """Drive ``name`` on a set: ``hand-tuned`` or a loaded file's name. The next cycle steps
    with it; what the navigator was using stays with its set (membership edits included)."""
    if session.use_behaviour_set(name, body.use, who=who):
        session.tuning.record(session)  # with a data folder: the version survives a restart
    return behaviour_out(session, name)


@router.post(
    "/{name}/sets",
    status_code=201,
    dependencies=[LiveOnly],
    responses=errors(400, 404, 409, 413, 422),
)
def load_behaviour_set(
    name: str,
    document: Annotated[
        dict[str, object],
        Body(
            description="a network file as nfnav train writes it (format nfnav-ts; 'fit' "
            "optional); it must take the inputs and give the outputs of the network it "
            "stands in for",
            examples=[_FILE_EXAMPLE],
        ),
    ],
    session: SessionDep,
    who: Actor,
    file: Annotated[
        str | None,
        Query(
            max_length=64,
            description="the set's name (the file's name); default NAME-vVERSION.json",
        ),
    ] = None,
) -> BehaviourOut:
    """Offer a network file as a set of ``name``, to switch to with PUT (not in use yet)."""
    session.behaviour_sets.require(name)
    net, fit = parse_upload(document)
    set_name = file if file is not None else f"{net.name}-v{net.version}.json"
    problem = upload_name_problem(set_name)
    if problem is not None:
        raise InvalidInputError(f"file {set_name!r} {problem}")
    loaded = NetworkSet(set_name, net, "upload", None, fit, loaded_by=who)
    session.add_behaviour_set(name, loaded, who=who)
    return behaviour_out(session, name)
