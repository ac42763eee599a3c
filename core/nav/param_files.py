"""Baseline parameter files: JSON beside ``core/nav/params`` into frozen dataclasses.

A file has ``format`` (checked), ``version``, ``comment`` (sources and design choices),
an optional ``grid`` object (:class:`~core.nav.grid.GridParams`; other nested objects on
request) and the controller's own keys. Unknown keys are an error that names the expected ones.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeVar

from core.nav.grid import GridParams
from core.nav.params import PARAMS_DIR

__all__ = ["load_param_file"]

T = TypeVar("T")


def load_param_file(
    cls: type[T],
    default_name: str,
    fmt: str,
    path: str | Path | None,
    nested: dict[str, type[Any]] | None = None,
) -> T:
    """Load ``path`` (or ``PARAMS_DIR / default_name``) of format ``fmt`` into ``cls``.

    ``nested`` maps keys whose objects become dataclasses of their own (default: ``grid``).
    """
    p = Path(path) if path is not None else PARAMS_DIR / default_name
    data: dict[str, Any] = json.loads(p.read_text())
    if data.get("format") != fmt:
        raise ValueError(f"{p}: not an {fmt} parameter file (format={data.get('format')!r})")
    body = {k: v for k, v in data.items() if k not in {"format", "version"}}
    for key, sub in (nested if nested is not None else {"grid": GridParams}).items():
        if key in body:
            body[key] = _build(sub, body[key], f"{p}: {key}")
    return _build(cls, body, str(p))


def _build(cls: type[T], data: dict[str, Any], where: str) -> T:
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; expected some of {sorted(names)}")
    return cls(**data)
