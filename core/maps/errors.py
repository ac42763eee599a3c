"""The map package's exceptions.

::

    ValueError
    └── MapFormatError            a map file or dict is malformed or fails validation
        └── MapFileNotFoundError  (also a FileNotFoundError) the file does not exist

Every message names where the problem is (a field path such as ``obstacles[2].radius_m`` or
a line number), the offending value, and how to fix it. One error may carry several
problems: validation reports all it finds, not just the first. Offending values are shown
with :func:`shown`, so a hostile file cannot make a message huge (or slow to build).
"""

from __future__ import annotations

import reprlib
from collections.abc import Sequence

__all__ = ["MapFileNotFoundError", "MapFormatError", "shown"]


class _ShortRepr(reprlib.Repr):
    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 128:  # repr() of a huge int is slow, or refused past 4300 digits
            digits = int(x.bit_length() * 0.30103)  # log10(2)
            return f"{'-' if x < 0 else ''}<an integer of about {digits} digits>"
        return super().repr_int(x, level)


_SHORT = _ShortRepr()
_SHORT.maxlevel = 3
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = _SHORT.maxset = 6
_SHORT.maxstring = _SHORT.maxother = 60
_SHORT.maxlong = 40


def shown(value: object, limit: int = 120) -> str:
    """``repr(value)`` for an error message: nesting, lengths and digits cut short (with
    ``...``), at most about ``limit`` characters, never expensive."""
    text = _SHORT.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class MapFormatError(ValueError):
    """A map that cannot be read or does not validate.

    ``problems`` lists each problem as one self-contained sentence; ``source`` is the file
    (or other origin) the map came from, or ``""``.
    """

    def __init__(self, problems: str | Sequence[str], *, source: str = "") -> None:
        self.problems: tuple[str, ...] = (
            (problems,) if isinstance(problems, str) else tuple(problems)
        )
        self.source = source
        super().__init__(self._render())

    def _render(self) -> str:
        prefix = f"{self.source}: " if self.source else ""
        if len(self.problems) == 1:
            return prefix + self.problems[0]
        lines = "\n".join(f"  - {p}" for p in self.problems)
        return f"{prefix}{len(self.problems)} problems:\n{lines}"


class MapFileNotFoundError(MapFormatError, FileNotFoundError):
    """The map file does not exist (catchable as either parent)."""

    def __init__(self, path: str) -> None:
        super().__init__(f"map file not found: {path}; check the path and the working directory")
