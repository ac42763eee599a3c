"""Behaviour networks from files in place of the hand-tuned ones (``--behaviour-params``).

A navigator with behaviours (BBFH, and CRBC, which shares them) loads its networks from the
files ``bbfh.json`` names. A network learned from demonstrations (``nfnav train``) or edited
by hand replaces one of them in two ways:

* :func:`apply_behaviour_params` swaps the networks of a navigator that already exists
  (under a planner too: its local controller's), the way ``nfnav run`` and ``nfnav bench``
  do and the console can, live;
* :func:`with_behaviour_params` gives :class:`~core.nav.params.BBFHParams` naming the files,
  for building a new navigator from them.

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
        have = [v.name for v in net.inputs], list(net.outputs)
        want = [v.name for v in like.inputs], list(like.outputs)
        if have != want:
            raise ValueError(
                f"{path}: the network takes inputs {have[0]} and gives outputs {have[1]}; "
                f"{name} needs inputs {want[0]} and outputs {want[1]}"
            )
    return net


def apply_behaviour_params(
    navigator: object, overrides: Mapping[str, str | Path]
) -> dict[str, str]:
    """Make ``navigator`` use the networks in ``overrides`` (``{name: file}``) from its next
    step on; returns ``{name: file}`` of what it now uses from files.

    Works on BBFH and CRBC, alone or under a planner (the local controller's networks
    change). Every file is loaded and checked before any network is swapped. ValueError when
    the navigator has no behaviour networks or a file does not fit (nothing changed then).
    """
    from core.plan.navigator import local_controller

    if not overrides:
        return {}
    local = local_controller(navigator)
    behaviours = getattr(local, "behaviours", None)
    replace = getattr(behaviours, "replace", None)
    network = getattr(behaviours, "network", None)
    if behaviours is None or not callable(replace) or not callable(network):
        name = getattr(local, "name", type(local).__name__)
        raise ValueError(
            f"controller {name!r} has no behaviour networks: --behaviour-params needs bbfh "
            "(or crbc)"
        )
    loaded = {
        name: load_behaviour_network(name, path, like=network(name))
        for name, path in overrides.items()
    }
    for name, net in loaded.items():
        replace(name, net, str(overrides[name]))
    # Keep the navigator's parameters saying which files its networks came from.
    holder: Any = local
    params = getattr(holder, "params", None)
    files = getattr(params, "behaviour_files", None)
    if (
        isinstance(files, dict)
        and dataclasses.is_dataclass(params)
        and not isinstance(params, type)
    ):
        new_files = {**files, **{k: Path(v) for k, v in overrides.items()}}
        holder.params = dataclasses.replace(params, behaviour_files=new_files)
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
