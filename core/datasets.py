"""Where nfnav's shipped data sets live (``data/`` of the project; see its README).

The sets are package data of :mod:`core` (``core/data``; ``data/`` at the top of a source
tree points there), so an installed wheel carries them. :func:`data_dir` answers
``$NFNAV_DATA`` when it is set (another copy of the same layout), else that package folder.
A missing set raises :class:`FileNotFoundError` naming the folder it looked in and how to
point nfnav elsewhere.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["DATA_SETS", "data_dir"]

DATA_SETS = ("barn", "broad", "worlds")


def data_dir(name: str | None = None) -> Path:
    """The data folder, or one data set's folder (``barn``, ``broad``, ``worlds``)."""
    if name is not None and name not in DATA_SETS:
        raise ValueError(f"unknown data set {name!r}: choose one of {', '.join(DATA_SETS)}")
    env = os.environ.get("NFNAV_DATA")
    root = Path(env) if env else Path(str(resources.files("core") / "data"))
    folder = root if name is None else root / name
    if not folder.is_dir():
        where = "NFNAV_DATA" if env else "nfnav's package data"
        raise FileNotFoundError(
            f"{folder}: no such data folder (from {where}); set NFNAV_DATA to a folder "
            f"holding {', '.join(DATA_SETS)}"
        )
    return folder
