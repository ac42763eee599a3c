"""Exceptions of :mod:`core.learn`."""

from __future__ import annotations

__all__ = ["DemoError"]


class DemoError(ValueError):
    """Demonstrations that cannot train a behaviour: not a recording, no behaviour inputs,
    no demonstration cycle, too short to hold a part out. The message names the file and
    what to change."""
