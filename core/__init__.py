"""nfnav core: everything that runs without a web server.

Sub-packages: ``fuzzy`` (Takagi-Sugeno networks), ``nav`` (certainty grid, BBFH and
baselines), ``sim`` (pymunk simulator), ``maps`` (map model, formats, importers),
``robots`` (robot geometry as data), ``bench`` (episodes and metrics), ``loc`` (localiser)
and ``drivers`` (device codecs and clients).
"""

__version__ = "0.1.0"
