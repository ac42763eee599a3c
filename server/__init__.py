"""nfnav server: the FastAPI app and the robot session (the command line is :mod:`cli`)."""

__version__ = "0.1.0"
