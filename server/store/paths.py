"""Where ``nfnav serve`` keeps its data by default: a per-user folder.

``$XDG_DATA_HOME/nfnav`` when ``XDG_DATA_HOME`` is set to an absolute path (the XDG base
directory rule), else ``~/.local/share/nfnav``. Only the CLI applies this default
(:func:`server.settings.load_settings` alone keeps ``data_dir`` None: in memory), and a
given ``--data-dir`` or ``NFNAV_DATA_DIR`` wins; an empty one keeps everything in memory.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

__all__ = ["default_data_dir"]


def default_data_dir(env: Mapping[str, str]) -> Path:
    """The per-user data folder for the environment ``env`` (not created here)."""
    xdg = env.get("XDG_DATA_HOME", "")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "nfnav"
    home = env.get("HOME")
    base = Path(home) if home else Path.home()
    return base / ".local" / "share" / "nfnav"
