"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half.

:func:`write_atomic` writes the data to a temporary file in the target's folder, flushes
and ``fsync``s it, renames it over the target with :func:`os.replace` (atomic on POSIX and
on Windows within one volume) and then ``fsync``s the folder so the rename itself survives
a power cut. On any failure the temporary file is removed and the target is untouched.

A process killed between the write and the rename leaves only a stray
``.<name>.<random>.tmp`` beside the target (never the target itself half-written);
:func:`stray_temp_files` lists them so a store can clean up at start.

Every place that saves maps, parameter sets or calibration results goes through here.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["TEMP_SUFFIX", "stray_temp_files", "write_atomic"]

TEMP_SUFFIX = ".tmp"
"""Suffix of the temporary files (they also start with ``.<target name>.``)."""


def write_atomic(
    path: str | os.PathLike[str], data: bytes | str, *, encoding: str = "utf-8"
) -> None:
    """Replace ``path`` with ``data`` atomically (text is encoded with ``encoding``).

    The folder must exist. Raises :class:`OSError` (the target then keeps its old content)
    when the folder is not writable, the disk is full and so on.
    """
    target = Path(path)
    payload = data.encode(encoding) if isinstance(data, str) else bytes(data)
    fd, tmp_name = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.name}.", suffix=TEMP_SUFFIX
    )
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp creates the file 0600: keep the mode of the file replaced, or give a new
        # one the mode open(..., "w") would.
        with contextlib.suppress(OSError):
            os.chmod(tmp, _mode_for(target))
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(target.parent)


def stray_temp_files(folder: str | os.PathLike[str]) -> list[Path]:
    """Temporary files that a killed writer left in ``folder`` (safe to delete)."""
    base = Path(folder)
    if not base.is_dir():
        return []
    return sorted(
        p
        for p in base.iterdir()
        if p.name.startswith(".") and p.name.endswith(TEMP_SUFFIX) and p.is_file()
    )


def _read_umask() -> int:
    # os.umask can only be read by setting it; done once, at import, before any threads of
    # ours run, so no file is created meanwhile with a wrong mode.
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


_UMASK = _read_umask()


def _mode_for(target: Path) -> int:
    """The replaced file's permission bits, else ``0o666`` minus the umask."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        return 0o666 & ~_UMASK


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return  # Windows: folders cannot be opened; NTFS journals the rename itself
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)
