"""Learned behaviour networks in the console: which network each behaviour drives on.

Per network of BBFH (the behaviours and the arbiter, :data:`core.nav.registry.NETWORK_NAMES`)
the session holds *sets*: the hand-tuned network (``"hand-tuned"``), the files given to
``nfnav serve --behaviour-params NAME=FILE`` (named by the file's name, and in use from the
start) and the files loaded into the running console (``POST /api/behaviours/{name}/sets``,
named by the operator). One set per network is *active*: its network is the one the
navigator steps with, under a planner too, and after a controller switch (the new
controller is built on the hand-tuned files, then the active sets are put in) or a reset
(which keeps the networks).

Switching (:meth:`BehaviourSets.activate`) keeps what the navigator was using with the set it
came from, so a membership edit made through ``/api/params/membership`` while a set was in
use is still there when the operator switches back to it. Every set is checked to take the
same inputs and give the same outputs as the hand-tuned network when it is added, so a
switch cannot fail.

Loaded files are copied under the session's parameter folder (``Tuning.folder``), so the
navigator's ``behaviour_files`` always name a file on disk.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from core.fuzzy import FuzzyConfigError, TSNetwork, save_network
from core.learn.fit_report import FitReport, read_network_document
from core.nav.behaviour_params import check_network_fits
from core.nav.registry import NETWORK_NAMES
from server.errors import InvalidInputError, NotAllowedError, NotFoundError
from server.schemas import DISPLAY_NAME_MAX_CHARS, display_name_problem
from server.settings import Settings, SettingsError

__all__ = [
    "HAND_TUNED",
    "MAX_SETS_PER_BEHAVIOUR",
    "BehaviourSets",
    "NetworkSet",
    "Origin",
    "load_flag_sets",
    "package_networks",
    "parse_upload",
    "read_network_file",
    "upload_name_problem",
]

HAND_TUNED = "hand-tuned"
#: Sets one network may hold, the hand-tuned one included: a console left running for days
#: with files loaded by script does not grow without end.
MAX_SETS_PER_BEHAVIOUR = 16

Origin = Literal["hand-tuned", "command-line", "upload"]


@dataclass(frozen=True, slots=True)
class NetworkSet:
    """One network a behaviour can drive on: its ``name`` (``"hand-tuned"`` or the file's),
    where it came from, the file it is read from (uploads: the session's copy), the fit
    report its file carries (``None`` for a network nobody fitted) and who loaded it."""

    name: str
    network: TSNetwork
    origin: Origin
    path: Path | None
    fit: FitReport | None = None
    loaded_by: str | None = None


def package_networks() -> dict[str, tuple[TSNetwork, Path]]:
    """The hand-tuned networks of the package (``core/nav/params``), with their files."""
    from core.fuzzy import load_network
    from core.nav.params import load_bbfh_params

    files = load_bbfh_params().behaviour_files
    return {name: (load_network(files[name]), Path(files[name])) for name in NETWORK_NAMES}


def read_network_file(path: Path) -> tuple[TSNetwork, FitReport | None]:
    """A network file and its fit report; ValueError saying what is wrong with it."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read it ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(f"expected a JSON object (a network file), got {type(data).__name__}")
    return read_network_document(data)


def load_flag_sets(
    settings: Settings, hand_tuned: Mapping[str, tuple[TSNetwork, Path]] | None = None
) -> list[tuple[str, NetworkSet]]:
    """The sets of ``settings.behaviour_params`` (``serve --behaviour-params NAME=FILE``),
    each read and checked against the hand-tuned network it replaces. A
    :class:`SettingsError` naming the flag, the file and what is wrong otherwise."""
    if not settings.behaviour_params:
        return []
    hand = hand_tuned if hand_tuned is not None else package_networks()
    out: list[tuple[str, NetworkSet]] = []
    for name, path in settings.behaviour_params:
        where = f"{settings.behaviour_params_label} {name}={path}"
        try:
            net, fit = read_network_file(path)
        except ValueError as exc:  # FuzzyConfigError too: it names the field
            raise SettingsError(
                f"{where}: {exc}; give a network file nfnav train wrote (format nfnav-ts)"
            ) from None
        problem = check_network_fits(name, net, hand[name][0])
        if problem is not None:
            raise SettingsError(f"{where}: {problem}; train it with nfnav train --behaviour {name}")
        out.append((name, NetworkSet(path.name, net, "command-line", path, fit)))
    return out


class BehaviourSets:
    """The sets of every network and the active one of each (module docstring).

    ``hand_tuned`` gives each network's hand-tuned network and its file; ``folder`` makes
    (on first use) the folder where loaded files are copied.
    """

    def __init__(
        self, hand_tuned: Mapping[str, tuple[TSNetwork, Path]], folder: Callable[[], Path]
    ) -> None:
        self._folder = folder
        self._sets: dict[str, dict[str, NetworkSet]] = {
            name: {HAND_TUNED: NetworkSet(HAND_TUNED, net, "hand-tuned", path)}
            for name, (net, path) in hand_tuned.items()
        }
        self._active = dict.fromkeys(self._sets, HAND_TUNED)
        self._uploads = 0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._sets)

    def require(self, name: str) -> None:
        """404 for a network the navigator does not have."""
        if name not in self._sets:
            raise NotFoundError(
                f"no behaviour network {name!r}: choose one of {', '.join(self._sets)} "
                "(GET /api/behaviours lists them)"
            )

    def sets(self, name: str) -> list[NetworkSet]:
        self.require(name)
        return list(self._sets[name].values())

    def active(self, name: str) -> str:
        self.require(name)
        return self._active[name]

    def hand_tuned(self, name: str) -> TSNetwork:
        self.require(name)
        return self._sets[name][HAND_TUNED].network

    def get(self, name: str, set_name: str) -> NetworkSet:
        """The set ``set_name`` of ``name``; 404 / 422 saying what exists."""
        self.require(name)
        chosen = self._sets[name].get(set_name)
        if chosen is None:
            raise InvalidInputError(
                f"use {set_name!r}: {name} has no such set; choose one of "
                f"{', '.join(self._sets[name])} (load a file with POST /api/behaviours/"
                f"{name}/sets)"
            )
        return chosen

    def in_use(self) -> dict[str, NetworkSet]:
        """The active sets that are not the hand-tuned one (what a fresh controller needs)."""
        return {
            name: self._sets[name][active]
            for name, active in self._active.items()
            if active != HAND_TUNED
        }

    def add(self, name: str, new: NetworkSet) -> NetworkSet:
        """Add ``new`` to ``name``'s sets (checked to fit the hand-tuned network; uploads
        are copied to the session's folder). 422 for a network or name that is unfit, 409
        for a name in use or too many sets."""
        self.require(name)
        problem = check_network_fits(name, new.network, self.hand_tuned(name))
        if problem is not None:
            raise InvalidInputError(f"{problem}; train it with nfnav train --behaviour {name}")
        have = self._sets[name]
        if new.name in have:
            raise NotAllowedError(
                f"{name} already has a set called {new.name!r}: give the file another name "
                "(?file=NAME)"
            )
        if len(have) >= MAX_SETS_PER_BEHAVIOUR:
            raise NotAllowedError(
                f"{name} holds {len(have)} sets, the most it may: restart the console to "
                "drop the loaded files"
            )
        if new.origin == "upload":
            self._uploads += 1
            folder = self._folder() / "behaviours"
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"{name}-{self._uploads}.json"
            save_network(new.network, path, None if new.fit is None else new.fit.to_dict())
            new = replace(new, path=path)
        have[new.name] = new
        return new

    def activate(self, name: str, set_name: str, live: TSNetwork | None) -> tuple[str, NetworkSet]:
        """Make ``set_name`` the active set of ``name``; ``live`` (the network the navigator
        was using, when it has one) stays with the set that was active. Returns the set
        that was active before and the one now."""
        chosen = self.get(name, set_name)
        before = self._active[name]
        if live is not None and before != set_name:
            kept = self._sets[name][before]
            self._sets[name][before] = replace(kept, network=live)
        self._active[name] = set_name
        return before, chosen

    def network_in_view(self, name: str, s: NetworkSet, live: TSNetwork | None) -> TSNetwork:
        """What ``s`` holds now: the navigator's own network for the active set (edits
        included), else the set's."""
        if live is not None and self._active[name] == s.name:
            return live
        return s.network

    def as_hand_tuned(self, live: Mapping[str, TSNetwork]) -> dict[str, TSNetwork]:
        """``live`` (the navigator's networks) with the hand-tuned network in place of every
        learned one in use: what the saved parameters of ``--data-dir`` hold, so a restart
        without the files never mixes a learned network's terms into a hand-tuned one."""
        out = dict(live)
        for name in self.in_use():
            if name in out:
                out[name] = self._sets[name][HAND_TUNED].network
        return out


def upload_name_problem(name: str) -> str | None:
    """What makes ``name`` unfit as a loaded file's name, in words; ``None`` when fit."""
    if not name.strip():
        return "must not be empty: give the file's name, e.g. wf_learned.json"
    if len(name) > DISPLAY_NAME_MAX_CHARS:
        return f"is longer than {DISPLAY_NAME_MAX_CHARS} characters: give a shorter name"
    if name == HAND_TUNED:
        return f"{HAND_TUNED!r} names the hand-tuned network: give the file's name"
    problem = display_name_problem(name)
    if problem is not None:
        return problem
    return None


def parse_upload(document: Mapping[str, object]) -> tuple[TSNetwork, FitReport | None]:
    """A network file's JSON sent to the console; 422 naming the field that is wrong
    (``body.rules[3].if: unknown term 'XX' ...``)."""
    try:
        return read_network_document(document)
    except FuzzyConfigError as exc:
        text = str(exc)
        field, sep, _rest = text.partition(": ")
        where = f"body.{text}" if sep and " " not in field else f"body: {text}"
        raise InvalidInputError(
            f"{where}; send the JSON of a network file nfnav train wrote (format nfnav-ts)"
        ) from None
