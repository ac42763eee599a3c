"""The drivers' tests run a P3-AT driver inside the test process, beside everything the
session has made so far. ``nfnav run`` and ``nfnav serve`` freeze what their set-up made
before a driver runs (:func:`core.realtime.freeze_setup`), so that a full garbage
collection, which holds the interpreter lock while it walks every object, cannot stall the
driver's reader past its 500 ms SIP watchdog; each test here does the same first (a test
process late in the suite holds hundreds of thousands of objects: full collections of
0.4–1.2 s were measured in one under load)."""

from __future__ import annotations

import pytest

from core.realtime import freeze_setup


@pytest.fixture(autouse=True)
def _frozen_setup() -> None:
    freeze_setup()
