"""Names of the localisation benches' cases and filters: light to import (no numpy, no
scipy), so the command line lists them in its help; the benches import them from here.

``LOC_SCENARIOS``: the CLI's scenario names → cases of
:func:`core.loc.synthetic.position_cases` (see :mod:`core.bench.loc_bench`).
``ORIENT_FILTERS``: the attitude filters of :mod:`core.bench.orient_bench`.
"""

from __future__ import annotations

from typing import Literal

__all__ = ["LOC_SCENARIOS", "ORIENT_FILTERS", "OrientFilterName"]

LOC_SCENARIOS: dict[str, str] = {
    "thesis-circle": "circle",
    "heading-noise": "circle_heading_noise",
    "static": "static",
    "far-start": "circle_far_start",
    "static-init": "circle_static_init",
}

OrientFilterName = Literal["kf", "kf-adaptive", "complementary", "gyro", "compass"]
ORIENT_FILTERS: tuple[OrientFilterName, ...] = (
    "kf",
    "kf-adaptive",
    "complementary",
    "gyro",
    "compass",
)
