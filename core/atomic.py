"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half.

:func:`write_atomic` writes the data to a temporary file in the target's folder, flushes
and ``fsync``s it, renames it over the target with :func:`os.replace` (atomic on POSIX and
on Windows within one volume) and then ``fsync``s the folder so the rename itself survives
a power cut. On any failure the temporary file is removed and the target is untouched.

A process killed between the write and the rename leaves only a stray
``.<name>.<random>.tmp`` beside the target (never the target itself half-written);
:func:`stray_temp_files` lists them, and :func:`remove_stray_temp_files` deletes those old
enough that no writer can still be busy with them (``nfnav serve`` does it at start for its
maps and data folders).

Every place that saves maps, parameter sets, calibration results, benchmark reports and
generated sources goes through here.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import time
from pathlib import Path

__all__ = ["TEMP_SUFFIX", "remove_stray_temp_files", "stray_temp_files", "write_atomic"]

TEMP_SUFFIX = ".tmp"
"""Suffix of the temporary files (they also start with ``.<target name>.``)."""

# ".<target name>.<8 characters of tempfile's alphabet>.tmp": what mkstemp makes below.
_TEMP_NAME = re.compile(r"\..+\.[a-z0-9_]{8}" + re.escape(TEMP_SUFFIX))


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
    """The temporary files of :func:`write_atomic` in ``folder``: left by a killed writer,
    or in use by a running one (see :func:`remove_stray_temp_files`)."""
    base = Path(folder)
    if not base.is_dir():
        return []
    return sorted(p for p in base.iterdir() if _TEMP_NAME.fullmatch(p.name) and p.is_file())


def remove_stray_temp_files(folder: str | os.PathLike[str], *, min_age_s: float) -> list[Path]:
    """Delete the temporary files of :func:`write_atomic` in ``folder`` last modified more
    than ``min_age_s`` seconds ago (a younger one may belong to a writer still at work, in
    this process or another); returns the files removed. Files that vanish meanwhile or
    cannot be removed are skipped: cleaning up must not stop a start."""
    removed: list[Path] = []
    now_s = time.time()
    for path in stray_temp_files(folder):
        try:
            if now_s - path.stat().st_mtime <= min_age_s:
                continue
            path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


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
