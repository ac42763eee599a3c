"""Behaviour networks from files in place of the hand-tuned ones (``--behaviour-params``).

A navigator with behaviours (BBFH, and CRBC, which shares them) loads its networks from the
files ``bbfh.json`` names. A network learned from demonstrations (``nfnav train``) or edited
by hand replaces one of them in two ways:

* :func:`apply_behaviour_params` swaps the networks of a navigator that already exists
  (under a planner too: its local controller's), the way ``nfnav run`` and ``nfnav bench``
  do and the console can, live;
* :func:`with_behaviour_params` gives :class:`~core.nav.params.BBFHParams` naming the files,
  for building a new navigator from them;
* :func:`install_behaviour_networks` puts networks already in memory (checked with
  :func:`check_network_fits`) into a navigator, as the console does when an operator
  switches a behaviour between its hand-tuned and learned networks.

Both check that each network takes the same inputs and gives the same outputs as the one it
replaces (the navigator feeds them by position) and refuse everything when one is wrong, so
a navigator is never left half changed. :func:`parse_behaviour_params` reads the command
line's ``NAME=FILE`` items.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from core.nav.registry import NETWORK_NAMES

if TYPE_CHECKING:
    from core.fuzzy import TSNetwork
    from core.nav.params import BBFHParams

__all__ = [
    "apply_behaviour_params",
    "check_network_fits",
    "has_behaviour_networks",
    "install_behaviour_networks",
    "load_behaviour_network",
    "parse_behaviour_params",
    "with_behaviour_params",
]


def parse_behaviour_params(specs: Iterable[str]) -> dict[str, Path]:
    """``["wall_following_left=wf.json", ...]`` -> ``{name: Path}``.

    ValueError, saying what to change, for a missing ``=``, an unknown network name, a name
    given twice or a file that does not exist.
    """
    out: dict[str, Path] = {}
    for spec in specs:
        name, sep, file = spec.partition("=")
        name, file = name.strip(), file.strip()
        if not sep or not name or not file:
            raise ValueError(f"{spec!r}: expected NAME=FILE, e.g. wall_following_left=wf.json")
        if name not in NETWORK_NAMES:
            raise ValueError(
                f"{spec!r}: unknown network {name!r}; choose one of {', '.join(NETWORK_NAMES)}"
            )
        if name in out:
            raise ValueError(f"{spec!r}: {name} is given twice")
        path = Path(file)
        if not path.is_file():
            raise ValueError(f"{spec!r}: no such file {file}")
        out[name] = path
    return out


def load_behaviour_network(name: str, path: str | Path, like: TSNetwork | None = None) -> TSNetwork:
    """The network in ``path`` for the navigator's network ``name``; with ``like`` (the
    network it will replace) its inputs and outputs must match. ValueError (a
    :class:`~core.fuzzy.FuzzyConfigError` for a malformed file) otherwise."""
    from core.fuzzy import load_network

    if name not in NETWORK_NAMES:
        raise ValueError(f"unknown network {name!r}: choose one of {', '.join(NETWORK_NAMES)}")
    net = load_network(path)
    if like is not None:
        problem = check_network_fits(name, net, like)
        if problem is not None:
            raise ValueError(f"{path}: {problem}")
    return net


def check_network_fits(name: str, net: TSNetwork, like: TSNetwork) -> str | None:
    """Why ``net`` cannot replace ``like`` as the navigator's network ``name`` (the
    navigator feeds its inputs by position and reads its outputs so), or ``None``."""
    have = [v.name for v in net.inputs], list(net.outputs)
    want = [v.name for v in like.inputs], list(like.outputs)
    if have == want:
        return None
    return (
        f"the network takes inputs {have[0]} and gives outputs {have[1]}; "
        f"{name} needs inputs {want[0]} and outputs {want[1]}"
    )


def _behaviours_of(navigator: object) -> tuple[Any, Any]:
    """The local controller (under a planner: its inner one) and its ``Behaviours``, or
    ``(local, None)`` when it has no behaviour networks."""
    from core.plan.navigator import local_controller

    local = local_controller(navigator)
    behaviours = getattr(local, "behaviours", None)
    if not callable(getattr(behaviours, "replace", None)) or not callable(
        getattr(behaviours, "network", None)
    ):
        return local, None
    return local, behaviours


def _require_behaviours(navigator: object) -> tuple[Any, Any]:
    """:func:`_behaviours_of`, or ValueError for a controller without behaviour networks."""
    local, behaviours = _behaviours_of(navigator)
    if behaviours is None:
        name = getattr(local, "name", type(local).__name__)
        raise ValueError(
            f"controller {name!r} has no behaviour networks: --behaviour-params needs bbfh "
            "(or crbc)"
        )
    return local, behaviours


def has_behaviour_networks(navigator: object) -> bool:
    """Whether ``navigator`` (or, under a planner, its local controller) has behaviour
    networks to swap: BBFH and CRBC do, the baselines do not."""
    return _behaviours_of(navigator)[1] is not None


def install_behaviour_networks(
    navigator: object, networks: Mapping[str, tuple[TSNetwork, str | Path | None]]
) -> None:
    """Make ``navigator`` use ``networks`` (``{name: (network, file or None)}``) from its
    next step on; the file, when given, is recorded as where the network came from.

    Every network is checked (:func:`check_network_fits`) before any is swapped. ValueError
    when the navigator has no behaviour networks or one does not fit (nothing changed).
    """
    local, behaviours = _require_behaviours(navigator)
    for name, (net, source) in networks.items():
        problem = check_network_fits(name, net, behaviours.network(name))
        if problem is not None:
            raise ValueError(f"{source or net.name}: {problem}")
    for name, (net, source) in networks.items():
        behaviours.replace(name, net, "" if source is None else str(source))
    # Keep the navigator's parameters saying which files its networks came from.
    holder: Any = local
    params = getattr(holder, "params", None)
    files = getattr(params, "behaviour_files", None)
    changed = {k: Path(src) for k, (_net, src) in networks.items() if src is not None}
    if (
        changed
        and isinstance(files, dict)
        and dataclasses.is_dataclass(params)
        and not isinstance(params, type)
    ):
        holder.params = dataclasses.replace(params, behaviour_files={**files, **changed})


def apply_behaviour_params(
    navigator: object, overrides: Mapping[str, str | Path]
) -> dict[str, str]:
    """Make ``navigator`` use the networks in ``overrides`` (``{name: file}``) from its next
    step on; returns ``{name: file}`` of what it now uses from files.

    Works on BBFH and CRBC, alone or under a planner (the local controller's networks
    change). Every file is loaded and checked before any network is swapped. ValueError when
    the navigator has no behaviour networks or a file does not fit (nothing changed then).
    """
    if not overrides:
        return {}
    _local, behaviours = _require_behaviours(navigator)
    loaded = {
        name: (load_behaviour_network(name, path, like=behaviours.network(name)), path)
        for name, path in overrides.items()
    }
    install_behaviour_networks(navigator, loaded)
    return {name: str(path) for name, path in overrides.items()}


def with_behaviour_params(params: BBFHParams, overrides: Mapping[str, str | Path]) -> BBFHParams:
    """``params`` with the files of ``overrides`` (``{name: file}``) in place of the
    hand-tuned ones; each file is loaded and checked against the network it replaces."""
    from core.fuzzy import load_network

    files = dict(params.behaviour_files)
    for name, path in overrides.items():
        if name not in files:
            raise ValueError(f"unknown network {name!r}: choose one of {', '.join(sorted(files))}")
        load_behaviour_network(name, path, like=load_network(files[name]))
        files[name] = Path(path)
    return dataclasses.replace(params, behaviour_files=files)
