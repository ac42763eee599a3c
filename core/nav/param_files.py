"""Baseline parameter files: JSON beside ``core/nav/params`` into frozen dataclasses.

A file has ``format`` (checked), ``version``, ``comment`` (sources and design choices),
an optional ``grid`` object (:class:`~core.nav.grid.GridParams`) and the controller's
own keys. Unknown keys are an error that names the expected ones.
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


def load_param_file(cls: type[T], default_name: str, fmt: str, path: str | Path | None) -> T:
    """Load ``path`` (or ``PARAMS_DIR / default_name``) of format ``fmt`` into ``cls``."""
    p = Path(path) if path is not None else PARAMS_DIR / default_name
    data: dict[str, Any] = json.loads(p.read_text())
    if data.get("format") != fmt:
        raise ValueError(f"{p}: not an {fmt} parameter file (format={data.get('format')!r})")
    body = {k: v for k, v in data.items() if k not in {"format", "version"}}
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    if "grid" in body:
        grid_names = {f.name for f in fields(GridParams)}
        unknown = sorted(set(body["grid"]) - grid_names)
        if unknown:
            raise ValueError(f"{p}: grid: unknown keys {unknown}; expected {sorted(grid_names)}")
        body["grid"] = GridParams(**body["grid"])
    unknown = sorted(set(body) - names)
    if unknown:
        raise ValueError(f"{p}: unknown keys {unknown}; expected some of {sorted(names)}")
    return cls(**body)
