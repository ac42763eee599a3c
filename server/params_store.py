"""The latest parameter version on disk: ``<data_dir>/params.json``, written atomically.

Kept apart from :mod:`server.tuning` (which applies the parameters to a session) so that
reading and writing the file needs nothing but the standard library and
:func:`core.atomic.write_atomic`. File layout (JSON)::

    {"format": "nfnav-params", "format_version": 1, "version": 7, "saved_unix_s": ...,
     "sim_noise": "none", "localiser_noises": {"position.q_diag": [...], ...},
     "controllers": {"bbfh": {"nav": {...}, "membership": {network: {input: {term: spec}}}}}}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core.atomic import write_atomic

__all__ = [
    "PARAMS_FILE",
    "ControllerParams",
    "NavScalar",
    "ParamsFileError",
    "ParamsSnapshot",
    "ParamsStore",
    "TermsMap",
    "read_snapshot",
]

TermsMap = dict[str, dict[str, dict[str, dict[str, Any]]]]
NavScalar = float | int | str | bool
PARAMS_FILE = "params.json"
"""The file in the data folder that holds the latest parameter version."""
_PARAMS_FORMAT = "nfnav-params"
_PARAMS_FORMAT_VERSION = 1
_ADVICE = "fix the file or delete it to start from the default parameters"


class ParamsFileError(ValueError):
    """The data folder's parameter file cannot be used; the message says how to fix it."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """One controller's saved settings: scalars and (BBFH) membership terms."""

    nav: dict[str, NavScalar] = field(default_factory=dict)
    membership: TermsMap | None = None


@dataclass(frozen=True, slots=True)
class ParamsSnapshot:
    """The parameters of one version, as :class:`ParamsStore` keeps them."""

    version: int
    sim_noise: str
    localiser_noises: dict[str, float | list[float]]
    controllers: dict[str, ControllerParams]
    saved_unix_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": _PARAMS_FORMAT,
            "format_version": _PARAMS_FORMAT_VERSION,
            "version": self.version,
            "saved_unix_s": self.saved_unix_s,
            "sim_noise": self.sim_noise,
            "localiser_noises": self.localiser_noises,
            "controllers": {
                name: {"nav": c.nav, "membership": c.membership}
                for name, c in sorted(self.controllers.items())
            },
        }

    @staticmethod
    def from_dict(data: object, source: str, advice: str = _ADVICE) -> ParamsSnapshot:
        """Check the shape of a parsed file; raises :class:`ParamsFileError` naming the field
        and ending with ``advice``."""

        def bad(where: str, what: str) -> ParamsFileError:
            return ParamsFileError(f"{source}: {where}: {what}; {advice}")

        if not isinstance(data, dict):
            raise bad("(document)", f"must be a JSON object, got {type(data).__name__}")
        if data.get("format") != _PARAMS_FORMAT:
            raise bad("format", f"must be {_PARAMS_FORMAT!r}, got {data.get('format')!r}")
        if data.get("format_version") != _PARAMS_FORMAT_VERSION:
            raise bad(
                "format_version",
                f"this nfnav reads version {_PARAMS_FORMAT_VERSION}, "
                f"got {data.get('format_version')!r}",
            )
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise bad("version", f"must be a whole number >= 1, got {version!r}")
        sim_noise = data.get("sim_noise")
        if not isinstance(sim_noise, str):
            raise bad("sim_noise", f"must be a noise spec string, got {sim_noise!r}")
        noises = data.get("localiser_noises")
        if not isinstance(noises, dict):
            raise bad("localiser_noises", f"must be an object, got {type(noises).__name__}")
        saved = data.get("saved_unix_s", 0.0)
        if isinstance(saved, bool) or not isinstance(saved, int | float):
            raise bad("saved_unix_s", f"must be a number, got {saved!r}")
        raw_controllers = data.get("controllers")
        if not isinstance(raw_controllers, dict):
            raise bad("controllers", "must be an object {controller: {nav, membership}}")
        controllers: dict[str, ControllerParams] = {}
        for name, entry in raw_controllers.items():
            where = f"controllers.{name}"
            if not isinstance(entry, dict) or set(entry) - {"nav", "membership"}:
                raise bad(where, "must be an object with nav and membership")
            nav = entry.get("nav", {})
            if not isinstance(nav, dict) or not all(
                isinstance(v, bool | int | float | str) for v in nav.values()
            ):
                raise bad(f"{where}.nav", "must map setting names to numbers, flags or names")
            membership = entry.get("membership")
            if membership is not None and not _is_terms_map(membership):
                raise bad(f"{where}.membership", "must be network -> input -> term -> spec")
            controllers[str(name)] = ControllerParams(dict(nav), membership)
        return ParamsSnapshot(version, sim_noise, dict(noises), controllers, float(saved))


def _is_terms_map(value: object) -> bool:
    return isinstance(value, dict) and all(
        isinstance(inputs, dict)
        and all(
            isinstance(terms, dict) and all(isinstance(spec, dict) for spec in terms.values())
            for terms in inputs.values()
        )
        for inputs in value.values()
    )


def read_snapshot(path: Path, advice: str = _ADVICE) -> ParamsSnapshot:
    """A parameter file (the layout above) read and checked; :class:`ParamsFileError`
    naming the file, the field and ending with ``advice`` otherwise."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParamsFileError(f"{path}: cannot read the parameters ({exc})") from exc
    except UnicodeDecodeError:
        raise ParamsFileError(f"{path}: not a text file; {advice}") from None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ParamsFileError(f"{path}: not valid JSON ({exc}); {advice}") from None
    return ParamsSnapshot.from_dict(data, str(path), advice)


class ParamsStore:
    """The latest parameter version in ``<folder>/params.json`` (written atomically)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    @property
    def path(self) -> Path:
        return self.folder / PARAMS_FILE

    def load(self) -> ParamsSnapshot | None:
        """The saved snapshot, ``None`` when nothing was saved yet."""
        path = self.path
        if not path.exists():
            return None
        return read_snapshot(path)

    def save(self, snapshot: ParamsSnapshot) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps(snapshot.to_dict(), indent=2, sort_keys=False, allow_nan=False)
        write_atomic(self.path, text + "\n")
