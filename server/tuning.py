"""Live tuning: the BBFH networks' membership functions and the localiser's filter noises.

Membership terms are addressed ``network -> input -> term label -> {kind, params}`` (the
networks are the navigator's ``behaviour_files`` keys: the four behaviours, the reverse
goal seeker and the arbiter; ``params`` follow ``core.fuzzy.membership.PARAMETER_NAMES``).
An edit is merged into the live network's ``network_to_dict`` form and read back with
``network_from_dict``, so it is validated exactly as a file would be; the edited networks
are written under a temporary folder owned by the session and a fresh navigator is built
from them with its ordinary constructor (the package's own files are never touched). The
new navigator starts with an empty certainty grid.

Filter noises are the localiser's process and measurement noises, addressed by their dotted
path in :func:`core.loc.params.localiser_params_to_dict` (``orientation.yaw.q_angle``,
``position.q_diag``, ...; rad², (m/s)², dB² as in the field names). An edit rebuilds the
localiser at the robot's pose.
"""

from __future__ import annotations

import copy
import math
import tempfile
from dataclasses import is_dataclass, replace
from pathlib import Path
from typing import Any

from core.fuzzy import FuzzyConfigError, network_from_dict, network_to_dict, save_network
from core.fuzzy.network import TSNetwork
from core.loc.errors import ConfigurationError
from core.loc.localiser import LocaliserParams
from core.loc.params import (
    load_localiser_params,
    localiser_params_from_dict,
    localiser_params_to_dict,
)
from core.loop import ONBOARD_LOCALISER_PARAMS
from core.nav.bbfh import BBFHNavigator
from server.errors import InvalidInputError, NotAllowedError

__all__ = [
    "NOISE_FIELDS",
    "TermsMap",
    "Tuning",
    "apply_terms",
    "live_networks",
    "noise_values",
    "terms_of",
]

TermsMap = dict[str, dict[str, dict[str, dict[str, Any]]]]

NOISE_FIELDS: tuple[str, ...] = tuple(
    [f"orientation.{axis}.{k}" for axis in ("roll", "pitch", "yaw") for k in ("q_angle", "q_bias")]
    + [f"orientation.{axis}.r_rad2" for axis in ("roll", "pitch", "yaw")]
    + ["position.q_diag", "position.r_encoder_diag", "position.r_rssi_db2"]
)


def live_networks(navigator: object, controller: str) -> dict[str, TSNetwork]:
    """The navigator's networks by ``behaviour_files`` key (BBFH only)."""
    behaviours = getattr(navigator, "behaviours", None)
    params = getattr(navigator, "params", None)
    files = getattr(params, "behaviour_files", None)
    if behaviours is None or not isinstance(files, dict):
        raise NotAllowedError(
            f"controller {controller!r} has no membership functions: switch to bbfh first"
        )
    return {name: getattr(behaviours, name) for name in files}


def terms_of(networks: dict[str, TSNetwork]) -> TermsMap:
    out: TermsMap = {}
    for name, net in networks.items():
        out[name] = {
            var.name: {
                label: {"kind": mf.kind, "params": list(mf.params)} for label, mf in var.terms
            }
            for var in net.inputs
        }
    return out


def apply_terms(networks: dict[str, TSNetwork], edit: TermsMap) -> dict[str, TSNetwork]:
    """The networks with ``edit`` merged in; a bad field raises 422 naming its path."""
    out = dict(networks)
    for name, inputs in edit.items():
        if name not in networks:
            raise InvalidInputError(
                f"terms.{name}: unknown network; expected one of {sorted(networks)}"
            )
        data = copy.deepcopy(network_to_dict(networks[name]))
        by_input = {v["name"]: v for v in data["inputs"]}  # type: ignore[attr-defined]
        for input_name, terms in inputs.items():
            if input_name not in by_input:
                raise InvalidInputError(
                    f"terms.{name}.{input_name}: unknown input; expected one of {sorted(by_input)}"
                )
            by_label = {t["label"]: t for t in by_input[input_name]["terms"]}
            for label, term in terms.items():
                where = f"terms.{name}.{input_name}.{label}"
                if label not in by_label:
                    raise InvalidInputError(
                        f"{where}: unknown term; expected one of {sorted(by_label)}"
                    )
                extra = sorted(set(term) - {"kind", "params"})
                if extra:
                    raise InvalidInputError(f"{where}: unknown keys {extra}; give kind and params")
                by_label[label].update(term)
        try:
            out[name] = network_from_dict(data)
        except FuzzyConfigError as exc:
            raise InvalidInputError(f"terms.{name}: {exc}") from None
    return out


def _get(data: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        data = data[part]
    return data


def noise_values(params: LocaliserParams) -> dict[str, float | list[float]]:
    data = localiser_params_to_dict(params)
    return {key: _get(data, key) for key in NOISE_FIELDS}


def _check_noise(key: str, value: object) -> None:
    values = value if isinstance(value, list) else [value]
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
            raise InvalidInputError(f"noises.{key}: give finite numbers >= 0 (got {value!r})")


class Tuning:
    """The session's edited parameters and the temporary folder their files live in."""

    def __init__(self) -> None:
        self._dir: tempfile.TemporaryDirectory[str] | None = None
        self.localiser_params: LocaliserParams = load_localiser_params(ONBOARD_LOCALISER_PARAMS)

    def folder(self) -> Path:
        if self._dir is None:
            self._dir = tempfile.TemporaryDirectory(prefix="nfnav-params-")
        return Path(self._dir.name)

    def close(self) -> None:
        if self._dir is not None:
            self._dir.cleanup()
            self._dir = None

    def build_navigator(
        self, current: BBFHNavigator, networks: dict[str, TSNetwork]
    ) -> BBFHNavigator:
        """A navigator like ``current`` (same robot and scalar settings) on ``networks``."""
        assert is_dataclass(current.params)
        # A fresh sub-folder per edit: the files a running navigator was built from stay put.
        folder = Path(tempfile.mkdtemp(prefix="v", dir=self.folder()))
        files = {}
        for name, net in networks.items():
            path = folder / f"{name}.json"
            save_network(net, path)
            files[name] = path
        return BBFHNavigator(current.robot, replace(current.params, behaviour_files=files))

    def edited_localiser(self, noises: dict[str, object]) -> LocaliserParams:
        unknown = sorted(set(noises) - set(NOISE_FIELDS))
        if unknown:
            raise InvalidInputError(
                f"noises: unknown keys {unknown}; expected some of {list(NOISE_FIELDS)}"
            )
        data = localiser_params_to_dict(self.localiser_params)
        for key, value in noises.items():
            _check_noise(key, value)
            *path, leaf = key.split(".")
            old = _get(data, ".".join(path))[leaf]
            if isinstance(old, list) != isinstance(value, list) or (
                isinstance(old, list) and isinstance(value, list) and len(old) != len(value)
            ):
                shape = f"a list of {len(old)} numbers" if isinstance(old, list) else "a number"
                raise InvalidInputError(f"noises.{key}: give {shape}")
            _get(data, ".".join(path))[leaf] = value
        try:
            return localiser_params_from_dict(data)
        except ConfigurationError as exc:
            raise InvalidInputError(f"noises: {exc}") from None
