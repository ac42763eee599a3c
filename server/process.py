"""Process-wide settings for a server process: it serves one robot, whose loop comes first.

:func:`tune_process` is called once the control loop starts
(:meth:`server.session.RobotSession.ensure_task`):

- Python's switch interval (``Settings.lock_switch_interval_s``): how long a thread may keep
  the interpreter lock while another waits for it, so the control thread waking for its
  cycle waits at most that long behind the web threads;
- glibc's mmap threshold (``Settings.malloc_mmap_threshold_bytes``): allocations above it
  are mapped from the OS and returned to it when freed. glibc's default threshold slides up
  to the largest block freed so far (32 MiB at most), after which the numpy grids and
  costmaps the planner allocates and frees every plan come from the heap, which fragments:
  a 50-viewer soak grew 12 MB in 280 s with the sliding threshold and 6.6 MB in 220 s with
  it fixed at 128 KiB (``python -m server.soak``-style probe, 2026-12-18). Elsewhere than
  glibc this is skipped;
- the garbage collector (:func:`core.realtime.freeze_setup`): what was set up so far is
  frozen, so a full collection no longer walks it with the interpreter lock held.
"""

from __future__ import annotations

import ctypes
import logging
import platform
import sys

from core.realtime import freeze_setup
from server.settings import Settings

__all__ = ["set_mmap_threshold", "tune_process"]

_M_MMAP_THRESHOLD = -3  # glibc's malloc.h
_log = logging.getLogger(__name__)


def set_mmap_threshold(size_bytes: int) -> bool:
    """Fix glibc's mmap threshold at ``size_bytes``; False where that is not possible."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(None)
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, int(size_bytes)))
    except (OSError, AttributeError):
        return False


def tune_process(settings: Settings) -> None:
    sys.setswitchinterval(settings.lock_switch_interval_s)
    size = settings.malloc_mmap_threshold_bytes
    if size is not None and not set_mmap_threshold(size):
        _log.debug("the mmap threshold could not be set (not glibc)")
    freeze_setup()
