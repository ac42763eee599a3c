"""Keeping Python's cyclic garbage collector out of a real-time loop.

A full (oldest-generation) collection walks every container object the process holds, with
the interpreter lock held: no other thread runs meanwhile. In a process with a few hundred
thousand objects that took 0.1–1.2 s on the 2-core build machine under load (gc callbacks
in a test run, 2026-12-18), longer than the P3-AT driver's 500 ms SIP watchdog, which then
stopped the robot ("no SIP for 611 ms"), and longer than many control periods.

:func:`freeze_setup` is called once a process has set up what lives as long as it (the
navigator, its kernels, the map, the web app): it collects once, then moves every object
left into the collector's permanent generation (:func:`gc.freeze`), so later collections
walk only what was made since. Objects freed by reference counting are freed as before;
only reference cycles among the frozen objects stay (nothing made at set-up is meant to go).
"""

from __future__ import annotations

import gc

__all__ = ["freeze_setup"]


def freeze_setup() -> int:
    """Collect, then freeze what is left; the number of objects now frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
