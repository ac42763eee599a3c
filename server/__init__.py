"""nfnav server: the FastAPI app, the robot session and the ``nfnav`` command line."""

__version__ = "0.1.0"
