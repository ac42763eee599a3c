"""The recording package's error: what went wrong and how to fix it, in one message."""

from __future__ import annotations

__all__ = ["RecordingError"]


class RecordingError(Exception):
    """A recording cannot be written or read (missing file, not MCAP, closed recorder ...)."""
