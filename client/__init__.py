"""A typed Python client of the nfnav console (``nfnav serve``).

    from client import Client

    with Client("http://127.0.0.1:8000", token="T") as nav:
        nav.load_map("cluttered")
        result = nav.run_to_goal(-6.0, -6.0, timeout_s=60, sim_time_limit_s=120)
        print(result.reached, result.time_s, result.path_length_m)

REST through :class:`Client` (httpx), telemetry through :class:`Telemetry` (the ``/ws``
websocket), teleop through :class:`TeleopSession`. Every route the client calls is in
:data:`ROUTES`; the server's operations it leaves out are in :data:`NOT_COVERED`.
"""

from client.errors import (
    ApiError,
    AuthError,
    ClientRequestError,
    ConflictError,
    InvalidInputError,
    NfnavError,
    NotFoundError,
    PayloadTooLargeError,
    ProtocolError,
    RateLimitedError,
    RequestTimeoutError,
    RunTimeoutError,
    ServerError,
    ServerUnreachableError,
    TelemetryError,
    TelemetryTimeoutError,
)
from client.http import Client
from client.models import AccessPointAdded, GoalSet, Grid, MapDocument, RunResult, StartSet
from client.routes import NOT_COVERED, PROTOCOL, ROUTES, Route
from client.telemetry import Telemetry
from client.teleop import TeleopSession

__all__ = [
    "NOT_COVERED",
    "PROTOCOL",
    "ROUTES",
    "AccessPointAdded",
    "ApiError",
    "AuthError",
    "Client",
    "ClientRequestError",
    "ConflictError",
    "GoalSet",
    "Grid",
    "InvalidInputError",
    "MapDocument",
    "NfnavError",
    "NotFoundError",
    "PayloadTooLargeError",
    "ProtocolError",
    "RateLimitedError",
    "RequestTimeoutError",
    "Route",
    "RunResult",
    "RunTimeoutError",
    "ServerError",
    "ServerUnreachableError",
    "StartSet",
    "Telemetry",
    "TelemetryError",
    "TelemetryTimeoutError",
    "TeleopSession",
]
